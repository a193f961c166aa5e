import test from 'node:test';
import assert from 'node:assert/strict';
import {
  formatDuration, progressFraction, formatPercent, progressText, etaText, formatRate, formatBytes,
  formatTimestamp, elapsedSeconds, formatValue, formatTick, formatCount, shortId, canCancel, canResume, canDelete, isTerminal,
} from '../js/format.js';

test('durations', () => {
  assert.equal(formatDuration(0), '0 s');
  assert.equal(formatDuration(7.24), '7.2 s');
  assert.equal(formatDuration(7), '7 s');
  assert.equal(formatDuration(42.4), '42 s');
  assert.equal(formatDuration(59.6), '1 min 00 s');
  assert.equal(formatDuration(185), '3 min 05 s');
  assert.equal(formatDuration(3599), '59 min 59 s');
  assert.equal(formatDuration(3600), '1 h 00 min');
  assert.equal(formatDuration(7380), '2 h 03 min');
  assert.equal(formatDuration(93600), '1 d 02 h');
  for (const bad of [null, undefined, '', NaN, Infinity, -1, 'abc']) assert.equal(formatDuration(bad), '—', String(bad));
});

test('progress fraction prefers the daemon fraction, else step/steps, clamped', () => {
  assert.equal(progressFraction(null), 0);
  assert.equal(progressFraction({ fraction: 0.25 }), 0.25);
  assert.equal(progressFraction({ step: 30, steps: 120 }), 0.25);
  assert.equal(progressFraction({ fraction: null, step: 60, steps: 120 }), 0.5);
  assert.equal(progressFraction({ fraction: 1.5 }), 1);
  assert.equal(progressFraction({ fraction: -2 }), 0);
  assert.equal(progressFraction({ step: 3, steps: 0 }), 0);
  assert.equal(progressFraction({ step: 3, steps: 10 }, 'completed'), 1);
});

test('percent, counts, progress text and ETA', () => {
  assert.equal(formatPercent(0), '0 %');
  assert.equal(formatPercent(0.045), '4.5 %');
  assert.equal(formatPercent(0.12), '12 %');
  assert.equal(formatPercent(0.999), '99 %');
  assert.equal(formatPercent(1), '100 %');
  assert.equal(formatPercent(NaN), '—');
  assert.equal(formatCount(20000), '20\u202f000');
  assert.equal(formatCount(999), '999');
  const p = { step: 1200, steps: 10000, fraction: 0.12, eta_s: 185 };
  assert.equal(progressText(p, 'running'), '12 % · 1\u202f200 / 10\u202f000 · ETA 3 min 05 s');
  assert.equal(progressText(p, 'cancelled'), '12 % · 1\u202f200 / 10\u202f000');
  assert.equal(progressText(null, 'queued'), 'waiting');
  assert.equal(progressText({ steps: 500 }, 'completed'), '100 % · 500 / 500');
  assert.equal(progressText(null, 'running'), '0 % · ETA —');
  assert.equal(etaText({ eta_s: null }), 'ETA —');
});

test('rates, bytes, values, ticks, ids', () => {
  assert.equal(formatRate(41.53), '41.5 steps/s');
  assert.equal(formatRate(250.2), '250 steps/s');
  assert.equal(formatRate(0.321), '0.32 steps/s');
  assert.equal(formatRate(null), '—');
  assert.equal(formatBytes(512), '512 B');
  assert.equal(formatBytes(1536), '1.5 KiB');
  assert.equal(formatBytes(3.2e6), '3.1 MiB');
  assert.equal(formatBytes(50 * 1024 ** 3), '50 GiB');
  assert.equal(formatBytes(undefined), '—');
  assert.equal(formatValue(0), '0');
  assert.equal(formatValue(0.123456), '0.1235');
  assert.equal(formatValue(1.5e-13), '1.500e-13');
  assert.equal(formatValue(123456), '1.235e5');
  assert.equal(formatValue(NaN), 'NaN');
  assert.equal(formatValue(-Infinity), '−∞');
  assert.equal(formatTick(0.00075), '7.5e-4');
  assert.deepEqual([0, 0.0005, 0.001].map((v, _, a) => formatTick(v, a)), ['0', '5e-4', '1e-3']);
  assert.deepEqual([0, 0.5, 1].map((v, _, a) => formatTick(v, a)), ['0', '0.5', '1']);
  assert.equal(formatTick(1500), '1500');
  assert.equal(shortId('01JF3Q6M2R8Z3W0B1M7C2K9D4E'), '…7C2K9D4E');
  assert.equal(shortId('abc'), 'abc');
});

test('timestamps and elapsed time', () => {
  assert.equal(formatTimestamp('2026-12-12T17:00:03Z'), '2026-12-12 17:00:03 UTC');
  assert.equal(formatTimestamp(0), '1970-01-01 00:00:00 UTC');
  assert.equal(formatTimestamp(null), '—');
  assert.equal(formatTimestamp('yesterday-ish'), '—');
  assert.equal(elapsedSeconds('2026-12-12T17:00:00Z', '2026-12-12T17:01:30Z'), 90);
  assert.equal(elapsedSeconds('2026-12-12T17:00:00Z', null, Date.parse('2026-12-12T17:00:10Z')), 10);
  assert.equal(elapsedSeconds(null, null), null);
});

test('which actions apply in which state', () => {
  assert.ok(canCancel('running') && canCancel('queued'));
  assert.ok(!canCancel('completed') && !canCancel('cancelling'));
  assert.ok(canResume('cancelled') && canResume('completed') && !canResume('running'));
  assert.ok(canDelete('failed') && !canDelete('running'));
  assert.ok(isTerminal('cancelled') && !isTerminal('interrupted'));
});
