// The trajectory analysis of a run (msd.csv, vacf.csv, analysis.json, written by
// `spflow run` when a run with particle frames completes, or by `spflow analyze`):
// parsing and the uPlot data of the job page's MSD (log-log) and VACF panels.
//
// Columns: README.md "Trajectories, MSD and VACF".  Pure, no DOM
// (web/test/trajectory.test.mjs).

/** A CSV of numbers with a header row -> {names, cols: {name: [numbers]}, rows}. */
export function parseCsv(text) {
  const lines = String(text || '').split(/\r?\n/).filter((l) => l.trim() !== '');
  if (!lines.length) return { names: [], cols: {}, rows: 0 };
  const names = lines[0].split(',').map((s) => s.trim());
  const cols = Object.fromEntries(names.map((n) => [n, []]));
  for (const line of lines.slice(1)) {
    const v = line.split(',');
    names.forEach((n, k) => {
      const x = Number(v[k]);
      cols[n].push(Number.isFinite(x) ? x : null);
    });
  }
  return { names, cols, rows: lines.length - 1 };
}

/**
 * The MSD panel: x = lag time > 0 (a log axis has no 0), the total MSD, the three
 * axes, and the fit MSD = sum_a (2 D_a t + c_a) over the fit window of analysis.json
 * (null outside it).  -> {data, series, labels}
 */
export function msdPanel(msd, analysis) {
  const c = msd.cols;
  const keep = (c.lag_time || []).map((t, k) => t > 0 && c.msd[k] > 0);
  const pick = (col) => (col || []).filter((_, k) => keep[k]);
  const t = pick(c.lag_time);
  const series = ['msd', 'msd_x', 'msd_y', 'msd_z'];
  const labels = ['MSD', 'x', 'y', 'z'];
  // a log axis: an axis that does not move (0) has no point on it
  const data = [t, ...series.map((n) => pick(c[n]).map((v) => (v > 0 ? v : null)))];
  const fit = analysis && analysis.msd_fit;
  if (fit && Number.isFinite(fit.D) && Number.isFinite(fit.D_x)) {
    const D = [fit.D_x, fit.D_y, fit.D_z], c0 = [fit.c_x, fit.c_y, fit.c_z].map((v) => Number(v) || 0);
    const tol = 1e-9 * Math.max(1, Math.abs(fit.to));
    const line = (x) => D.reduce((s, d, a) => s + 2 * d * x + c0[a], 0);
    data.push(t.map((x) => (x >= fit.from - tol && x <= fit.to + tol && line(x) > 0 ? line(x) : null)));
    series.push('msd_fit');
    labels.push(`fit: D = ${formatD(fit.D)} dx²/τ`);
  }
  return { data, series, labels };
}

/** The VACF panel: normalised translational and rotational autocorrelations against lag time. */
export function vacfPanel(vacf) {
  const c = vacf.cols;
  const series = ['vacf_normalised', 'wacf_normalised'].filter((n) => Array.isArray(c[n]));
  return { data: [c.lag_time || [], ...series.map((n) => c[n])], series, labels: series.map((n) => (n === 'vacf_normalised' ? 'velocity' : 'angular velocity')) };
}

/** A short description of analysis.json for the note under the plots. */
export function analysisNote(a) {
  if (!a) return '';
  const fit = a.msd_fit || {};
  const parts = [`${a.frames_used} of ${a.frames} particle frames, every ${a.frame_interval_steps} steps (Δt = ${formatD(a.frame_interval)} τ), ${a.particles} particle${a.particles === 1 ? '' : 's'}`];
  if (Number.isFinite(fit.D)) parts.push(`D = ${formatD(fit.D)} dx²/τ from MSD = 2 D t + c over lag times ${formatD(fit.from)}–${formatD(fit.to)} τ (${fit.points} lags; ${fit.window_rule})`);
  else parts.push('no diffusion fit (fewer than two lags)');
  return parts.join('; ') + '.';
}

function formatD(v) {
  const x = Number(v);
  if (!Number.isFinite(x)) return String(v);
  return x === 0 ? '0' : Math.abs(x) >= 1e-3 && Math.abs(x) < 1e4 ? String(Number(x.toPrecision(4))) : x.toExponential(3);
}
