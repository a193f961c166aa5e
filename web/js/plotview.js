// One uPlot panel as the job page and the compare view draw it: units on the
// axes, drag-to-zoom (x) with a reset, a log (or asinh, for signed series)
// y scale, and the summary's mean ± standard error drawn as a band over the
// averaging window.  DOM + uPlot; the numbers come from plots.js.

import uPlot from '../vendor/uPlot.esm.js';
import * as fmt from './format.js';
import { axisLabel, unitOf } from './units.js';
import { SERIES_COLORS, logDistr, asinhLinear } from './plots.js';

function alpha(hex, a) {
  const v = parseInt(hex.slice(1), 16);
  return `rgba(${(v >> 16) & 255}, ${(v >> 8) & 255}, ${v & 255}, ${a})`;
}

/** Short symbols for the y axis of the preset multi-series panels (the title says the rest). */
const PANEL_SYMBOL = { vp: 'v_p', eta_eff: 'η_eff, η_E', mobility: 'μ', ions: 'ions', kT: 'kT', msd: 'MSD', vacf: 'C(t) / C(0)' };

/** The y-axis label of a panel: the series' label and unit, or a symbol and the shared unit. */
export function yLabel(title, series, id) {
  if (series.length === 1) return axisLabel(series[0]);
  const units = [...new Set(series.map(unitOf))];
  const name = PANEL_SYMBOL[id] || title;
  return units.length === 1 && units[0] && units[0] !== '1' ? `${name} [${units[0]}]` : name;
}

export class PlotPanel {
  /**
   * el: container; opts: {id, title, series: [names], labels (legend names, default
   * the series names), x: x column name, log: bool, logx: bool (log10 x; every x > 0), bands: [{i, mean, stderr, xFrom, xTo}] (xTo absent: to the right edge),
   * ylabel, height}
   */
  constructor(el, data, opts) {
    this.el = el;
    this.opts = opts;
    this.zoomed = false;
    this.bands = opts.bands || [];
    this.build(data);
    el.addEventListener('dblclick', () => { this.zoomed = false; });
  }

  build(data) {
    const o = this.opts;
    const cols = data.slice(1);
    const distr = o.log ? logDistr(cols) : 1;
    const width = Math.max(300, this.el.clientWidth - 10);
    const labels = o.labels || o.series;
    const uopts = {
      title: o.title,
      width, height: o.height || 230,
      scales: { x: o.logx ? { time: false, distr: 3, log: 10 } : { time: false }, y: { distr, log: 10, asinh: asinhLinear(cols) } },
      cursor: { drag: { x: true, y: false, setScale: true } },
      series: [
        { label: o.x, value: (u, v) => fmt.formatValue(v) },
        ...o.series.map((n, i) => ({ label: labels[i], stroke: SERIES_COLORS[i % SERIES_COLORS.length], width: 1.5, spanGaps: true, value: (u, v) => fmt.formatValue(v) })),
      ],
      axes: [
        { label: axisLabel(o.x), values: (u, vals) => vals.map((v) => fmt.formatTick(v, vals)) },
        {
          label: o.ylabel || yLabel(o.title, o.series, o.id),
          values: (u, vals) => vals.map((v) => fmt.formatTick(v, vals)),
          size: (u, vals) => 18 + 7 * Math.max(3, ...(vals || []).map((t) => String(t).length)),
        },
      ],
      hooks: {
        draw: [(u) => this.drawBands(u)],
        // The legend shows the latest values unless the cursor is over the plot.
        ready: [(u) => { if (u.data[0].length) u.setLegend({ idx: u.data[0].length - 1 }); }],
        setSelect: [() => { this.zoomed = true; }],
      },
    };
    if (this.u) this.u.destroy();
    this.el.replaceChildren();
    this.u = new uPlot(uopts, data, this.el);
    this.el.dataset.distr = String(distr);
  }

  /** Mean ± error bands of the summary, from the averaging window to the right edge. */
  drawBands(u) {
    if (!this.bands.length) return;
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    for (const b of this.bands) {
      const colour = SERIES_COLORS[b.i % SERIES_COLORS.length];
      const xs = b.xFrom === null || b.xFrom === undefined ? left : Math.max(left, u.valToPos(b.xFrom, 'x', true));
      const xe = b.xTo === null || b.xTo === undefined ? left + width : Math.min(left + width, u.valToPos(b.xTo, 'x', true));
      if (!(xe > xs)) continue;
      const yLo = u.valToPos(b.mean - b.stderr, 'y', true), yHi = u.valToPos(b.mean + b.stderr, 'y', true);
      const ym = u.valToPos(b.mean, 'y', true);
      if (![yLo, yHi, ym].every(Number.isFinite)) continue;
      ctx.fillStyle = alpha(colour, 0.18);
      ctx.fillRect(xs, Math.min(yLo, yHi), xe - xs, Math.max(2, Math.abs(yLo - yHi)));
      ctx.strokeStyle = alpha(colour, 0.9);
      ctx.lineWidth = 1.5;
      ctx.setLineDash([6, 4]);
      ctx.beginPath();
      ctx.moveTo(xs, ym);
      ctx.lineTo(xe, ym);
      ctx.stroke();
    }
    ctx.restore();
  }

  setData(data) {
    // Keep a zoomed x range while new rows stream in.
    this.u.setData(data, !this.zoomed);
    if (!(this.u.cursor.left >= 0) && data[0].length) this.u.setLegend({ idx: data[0].length - 1 });
  }

  resetZoom(data) {
    this.zoomed = false;
    this.u.setData(data, true);
  }

  setBands(bands) { this.bands = bands || []; this.u.redraw(false, false); }

  resize() { this.u.setSize({ width: Math.max(300, this.el.clientWidth - 10), height: this.opts.height || 230 }); }

  destroy() { this.u.destroy(); }
}
