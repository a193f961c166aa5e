// Formatting of progress, ETA, durations, sizes and timestamps for the page.
// Pure functions, no DOM: node --test covers them (web/test/format.test.mjs).

/** Job states, in the order the state filter lists them (service.md "States"). */
export const STATES = ['queued', 'running', 'cancelling', 'completed', 'failed', 'cancelled', 'interrupted'];

/** States after which a job never changes again (unless resumed as a new run). */
export const TERMINAL_STATES = new Set(['completed', 'failed', 'cancelled']);

export function isTerminal(state) { return TERMINAL_STATES.has(state); }

/** Whether the cancel button applies to a job in this state. */
export function canCancel(state) { return state === 'queued' || state === 'running' || state === 'interrupted'; }

/** Whether resume (continue from the last checkpoint) applies. */
export function canResume(state) { return state === 'completed' || state === 'cancelled' || state === 'failed' || state === 'interrupted'; }

/** Whether delete applies (finished jobs only; the daemon answers 409 otherwise). */
export function canDelete(state) { return isTerminal(state); }

function pad2(n) { return String(n).padStart(2, '0'); }

/**
 * Human duration for a number of seconds:
 *   7.2 -> "7 s", 185 -> "3 min 05 s", 7380 -> "2 h 03 min", 93600 -> "1 d 02 h".
 * Returns "—" for null, undefined, NaN, Infinity or negative input.
 */
export function formatDuration(seconds) {
  if (seconds === null || seconds === undefined || seconds === '') return '—';
  const s = Number(seconds);
  if (!Number.isFinite(s) || s < 0) return '—';
  if (s < 10) return `${Math.round(s * 10) / 10} s`.replace('.0 s', ' s');
  let t = Math.round(s);
  if (t < 60) return `${t} s`;
  if (t < 3600) return `${Math.floor(t / 60)} min ${pad2(t % 60)} s`;
  t = Math.round(s / 60);           // minutes
  if (t < 24 * 60) return `${Math.floor(t / 60)} h ${pad2(t % 60)} min`;
  t = Math.round(s / 3600);         // hours
  return `${Math.floor(t / 24)} d ${pad2(t % 24)} h`;
}

/**
 * Fraction done in [0, 1] from a progress object {fraction, step, steps}:
 * the daemon's fraction when it is a finite number, else step / steps, else 0.
 * A completed job is always 1.
 */
export function progressFraction(progress, state) {
  if (state === 'completed') return 1;
  if (!progress) return 0;
  let f = Number(progress.fraction);
  if (progress.fraction === null || progress.fraction === undefined || !Number.isFinite(f)) {
    const step = Number(progress.step), steps = Number(progress.steps);
    f = Number.isFinite(step) && Number.isFinite(steps) && steps > 0 ? step / steps : 0;
  }
  return Math.min(1, Math.max(0, f));
}

/** "42 %" (whole percent below 10 % gets one decimal: "4.5 %"). */
export function formatPercent(fraction) {
  const f = Number(fraction);
  if (!Number.isFinite(f)) return '—';
  const p = Math.min(100, Math.max(0, f * 100));
  if (p > 0 && p < 10) return `${(Math.floor(p * 10) / 10).toFixed(1)} %`;
  return `${Math.floor(p)} %`;
}

/** Integer with thin grouping: 20000 -> "20 000". */
export function formatCount(n) {
  const v = Number(n);
  if (!Number.isFinite(v)) return '—';
  return Math.round(v).toString().replace(/\B(?=(\d{3})+(?!\d))/g, '\u202f');
}

/**
 * The text next to a progress bar: what the row of the queue shows.
 *   running:  "12 % · 1 200 / 10 000 · ETA 3 min 05 s"
 *   queued:   "queued"
 *   completed: "100 % · 10 000 / 10 000"
 */
export function progressText(progress, state) {
  if (state === 'queued') return 'waiting';
  const f = progressFraction(progress, state);
  const parts = [formatPercent(f)];
  if (progress && progress.steps !== undefined && progress.steps !== null) {
    const step = state === 'completed' && (progress.step === undefined || progress.step === null) ? progress.steps : progress.step;
    parts.push(`${formatCount(step ?? 0)} / ${formatCount(progress.steps)}`);
  }
  if (state === 'running') parts.push(etaText(progress));
  return parts.join(' · ');
}

/** "ETA 3 min 05 s", or "ETA —" when the daemon has no estimate yet. */
export function etaText(progress) {
  const eta = progress ? progress.eta_s : null;
  return `ETA ${formatDuration(eta)}`;
}

/** Steps per second: "41.5 steps/s", "0.32 steps/s", "—". */
export function formatRate(stepsPerS) {
  const v = Number(stepsPerS);
  if (stepsPerS === null || stepsPerS === undefined || !Number.isFinite(v) || v < 0) return '—';
  if (v >= 100) return `${Math.round(v)} steps/s`;
  if (v >= 1) return `${v.toFixed(1)} steps/s`;
  return `${v.toPrecision(2)} steps/s`;
}

/** Bytes: 512 -> "512 B", 1536 -> "1.5 KiB", 3.2e6 -> "3.1 MiB". */
export function formatBytes(n) {
  const v = Number(n);
  if (n === null || n === undefined || !Number.isFinite(v) || v < 0) return '—';
  const units = ['B', 'KiB', 'MiB', 'GiB', 'TiB'];
  let x = v, u = 0;
  while (x >= 1024 && u < units.length - 1) { x /= 1024; u++; }
  if (u === 0) return `${Math.round(x)} B`;
  return `${x < 10 ? x.toFixed(1) : Math.round(x)} ${units[u]}`;
}

/**
 * An RFC 3339 timestamp (or epoch seconds) as "2026-12-12 17:00:03 UTC";
 * "—" when absent or unparsable.
 */
export function formatTimestamp(ts) {
  if (ts === null || ts === undefined || ts === '') return '—';
  const d = typeof ts === 'number' ? new Date(ts * 1000) : new Date(ts);
  if (Number.isNaN(d.getTime())) return '—';
  return `${d.getUTCFullYear()}-${pad2(d.getUTCMonth() + 1)}-${pad2(d.getUTCDate())} ` +
    `${pad2(d.getUTCHours())}:${pad2(d.getUTCMinutes())}:${pad2(d.getUTCSeconds())} UTC`;
}

/** Seconds between two timestamps (end defaults to now); null if start missing. */
export function elapsedSeconds(start, end, now = Date.now()) {
  if (!start) return null;
  const a = new Date(start).getTime();
  const b = end ? new Date(end).getTime() : now;
  if (!Number.isFinite(a) || !Number.isFinite(b)) return null;
  return Math.max(0, (b - a) / 1000);
}

/** A number for a table or a plot legend: 4 significant digits, exponent form for tiny/huge. */
export function formatValue(x) {
  if (x === null || x === undefined) return '—';
  const v = Number(x);
  if (Number.isNaN(v)) return 'NaN';
  if (!Number.isFinite(v)) return v > 0 ? '∞' : '−∞';
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(3).replace('e+', 'e');
  return String(Number(v.toPrecision(4)));
}

/**
 * An axis tick label: short, and the same style for every tick of an axis
 * when given the axis's tick values (exponent form if any needs it).
 *   formatTick(0.00075) -> "7.5e-4", formatTick(1500) -> "1500", formatTick(0.25) -> "0.25"
 */
export function formatTick(v, all = null) {
  if (v === null || v === undefined || !Number.isFinite(Number(v))) return '';
  const x = Number(v);
  const useExp = (all || [x]).some((t) => t !== 0 && t !== null && (Math.abs(t) >= 1e5 || Math.abs(t) < 1e-2));
  if (x === 0) return '0';
  if (useExp) {
    const [m, e] = x.toExponential(2).split('e');
    return `${String(Number(m))}e${Number(e)}`;
  }
  return String(Number(x.toPrecision(4)));
}

/** A short id for narrow columns: the last 8 characters. */
export function shortId(id) {
  const s = String(id ?? '');
  return s.length > 10 ? '…' + s.slice(-8) : s;
}
