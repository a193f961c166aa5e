// Numbers behind the 3-D particle view: per-instance transforms and colours
// from a particle frame (GET /jobs/{id}/particles), colour by species or by
// speed.  The particles answer holds positions only, so the speed is the
// displacement to the previous frame over the time between them (minimum
// image in the periodic box): a frame-averaged speed, labelled as such.
//
// Pure, no DOM (web/test/particles3d.test.mjs).

import { VIRIDIS } from './colormap.js';
import { minImage } from './slice.js';
import { SERIES_COLORS } from './plots.js';

function hexRGB(hex) {
  const v = parseInt(hex.slice(1), 16);
  return [((v >> 16) & 255) / 255, ((v >> 8) & 255) / 255, (v & 255) / 255];
}

/** A frame as flat typed arrays: {n, pos: Float32Array(3n), radius: Float32Array(n), species: Int32Array(n)}. */
export function packFrame(frame) {
  const ps = (frame && frame.particles) || [];
  const n = ps.length;
  const pos = new Float32Array(3 * n), radius = new Float32Array(n), species = new Int32Array(n);
  ps.forEach((p, k) => {
    pos[3 * k] = p.r[0]; pos[3 * k + 1] = p.r[1]; pos[3 * k + 2] = p.r[2];
    radius[k] = Number(p.radius) || 0;
    species[k] = Number(p.species) || 0;
  });
  return { n, pos, radius, species, step: frame ? frame.step : null, time: frame ? frame.time : null, box: frame ? frame.box : null };
}

/**
 * Speed of each particle from two packed frames (same particles, same order):
 * |minimum-image displacement| / (t - t_prev).  null when it cannot be formed
 * (no previous frame, another count, no time difference).
 */
export function frameSpeeds(cur, prev, box) {
  if (!cur || !prev || cur.n !== prev.n || !(cur.time > prev.time) || !Array.isArray(box)) return null;
  const dt = cur.time - prev.time;
  const out = new Float32Array(cur.n);
  for (let k = 0; k < cur.n; k++) {
    let s = 0;
    for (let a = 0; a < 3; a++) {
      const d = minImage(cur.pos[3 * k + a] - prev.pos[3 * k + a], box[a]);
      s += d * d;
    }
    out[k] = Math.sqrt(s) / dt;
  }
  return out;
}

/**
 * RGB colours (0..1, Float32Array(3n)) of the instances.
 *   by 'species': the plot colours (Okabe–Ito) per species index;
 *   by 'speed': viridis on [0, max speed] (grey when speeds is null).
 * Returns {colors, legend: [{label, css}] , range: [lo, hi] | null}.
 */
export function frameColours(frame, by, speeds) {
  const n = frame.n;
  const colors = new Float32Array(3 * n);
  if (by === 'speed') {
    if (!speeds) {
      colors.fill(0.6);
      return { colors, legend: [{ label: 'speed needs two frames', css: '#999999' }], range: null };
    }
    let hi = 0;
    for (let k = 0; k < n; k++) if (speeds[k] > hi) hi = speeds[k];
    for (let k = 0; k < n; k++) {
      const i = hi > 0 ? Math.min(255, Math.floor((speeds[k] / hi) * 256)) : 0;
      colors[3 * k] = VIRIDIS[3 * i] / 255; colors[3 * k + 1] = VIRIDIS[3 * i + 1] / 255; colors[3 * k + 2] = VIRIDIS[3 * i + 2] / 255;
    }
    return { colors, legend: [], range: [0, hi] };
  }
  const seen = new Map();
  for (let k = 0; k < n; k++) {
    const s = frame.species[k];
    const hex = SERIES_COLORS[s % SERIES_COLORS.length];
    const c = hexRGB(hex);
    colors[3 * k] = c[0]; colors[3 * k + 1] = c[1]; colors[3 * k + 2] = c[2];
    seen.set(s, (seen.get(s) || 0) + 1);
  }
  const legend = [...seen.entries()].sort((a, b) => a[0] - b[0]).map(([s, c]) => ({ label: `species ${s} (${c})`, css: SERIES_COLORS[s % SERIES_COLORS.length] }));
  return { colors, legend, range: null };
}

/**
 * A synthetic frame of n particles on a jittered lattice filling `box`
 * (for the frame-rate measurement and tests), two species.
 */
export function syntheticFrame(n, box, radius, seed = 1) {
  let s = seed;
  const rnd = () => ((s = (s * 16807) % 2147483647) / 2147483647);
  const m = Math.ceil(Math.cbrt(n));
  const particles = [];
  for (let k = 0; k < n; k++) {
    const i = k % m, j = Math.floor(k / m) % m, l = Math.floor(k / (m * m));
    particles.push({
      r: [(i + 0.5 + 0.2 * (rnd() - 0.5)) * box[0] / m, (j + 0.5 + 0.2 * (rnd() - 0.5)) * box[1] / m, (l + 0.5 + 0.2 * (rnd() - 0.5)) * box[2] / m],
      radius, species: k % 2,
    });
  }
  return { step: 0, time: 0, box, particles };
}
