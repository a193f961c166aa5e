// Units and readable labels of the run's quantities (job-spec.md "Units"):
// lattice units as in KAPSEL, lengths in dx (the grid spacing, mesh.dx), times
// in tau = rho dx^2 / eta, charges in e, energies of the ions in kT.  The
// engine computes in whatever units rho, eta and dx are given in; the labels
// say which combination a number is.
//
// Pure, no DOM (web/test/units.test.mjs).

/** The dimension of each observable family, as a unit string. */
const UNIT_RULES = [
  [/^step$/, ''],
  [/^time$/, 'τ'],
  [/^strain$/, '1'],
  [/^kinetic_energy/, 'ρ dx⁵/τ²'],
  [/^max_divergence/, '1/τ'],
  [/^(mean_velocity|vp)_/, 'dx/τ'],
  [/^wp_/, '1/τ'],
  [/^fh_/, 'ρ dx⁴/τ²'],
  [/^th_/, 'ρ dx⁵/τ²'],
  [/^shear_rate/, '1/τ'],
  [/^stress_/, 'η/τ'],
  [/^eta_/, 'η'],
  [/^wall_gap/, 'dx'],
  [/^(total_charge|total_ion_charge)/, 'e'],
  [/^ion_total/, 'ions'],
  [/^free_energy/, 'kT'],
  [/^mobility/, 'e dx²/(kT τ)'],        // (dx/τ) / (kT/(e dx))
  [/^kT_/, 'ρ dx⁵/τ²'],                 // an energy: M V² with M in ρ dx³
  // the trajectory analysis (msd.csv, vacf.csv)
  [/^lag_time$/, 'τ'],
  [/^msd/, 'dx²'],
  [/^(vacf|wacf)_normalised$/, '1'],
  [/^vacf$/, 'dx²/τ²'],
  [/^wacf$/, '1/τ²'],
];

/** Unit of an observable ('' when dimensionless or unknown). */
export function unitOf(name) {
  for (const [re, u] of UNIT_RULES) if (re.test(name)) return u;
  return '';
}

const NICE = {
  step: 'step', time: 'time t', strain: 'strain γ = S t', kinetic_energy: 'kinetic energy',
  max_divergence: 'max |∇·u|', shear_rate_obs: 'observed shear rate', stress_xy: 'shear stress σxy',
  stress_xx: 'normal stress σxx', stress_zx: 'stress σzx', stress_xy_inertia: 'σxy (inertial part)',
  eta_eff: 'η_eff', eta_einstein: 'η Einstein (1 + 2.5φ)', wall_gap_min: 'smallest wall gap',
  total_charge: 'total charge', total_ion_charge: 'total ion charge',
  free_energy_ideal: 'ideal free energy', free_energy_electrostatic: 'electrostatic free energy',
  kT_particles: 'kT from the particle velocities',
  lag_time: 'lag time t', msd: 'mean-square displacement', vacf_normalised: 'autocorrelation ⟨V(0)·V(t)⟩ / ⟨V²⟩',
  wacf_normalised: '⟨W(0)·W(t)⟩ / ⟨W²⟩',
};

/** A readable name of an observable (per-species suffixes kept). */
export function labelOf(name) {
  if (NICE[name]) return NICE[name];
  const m = /^(vp|wp|fh|th|mean_velocity)_([xyz])(?:_(\d+))?$/.exec(name);
  if (m) {
    const base = { vp: 'particle velocity v', wp: 'particle angular velocity ω', fh: 'hydrodynamic force F', th: 'hydrodynamic torque T', mean_velocity: 'mean fluid velocity u' }[m[1]];
    return `${base}_${m[2]}${m[3] !== undefined ? ` (species ${m[3]})` : ''}`;
  }
  const s = /^(.*)_(\d+)$/.exec(name);
  if (s && NICE[s[1]]) return `${NICE[s[1]]} (species ${s[2]})`;
  return name;
}

/** Axis label "label [unit]" (no brackets when dimensionless). */
export function axisLabel(name) {
  const u = unitOf(name);
  return u && u !== '1' ? `${labelOf(name)} [${u}]` : labelOf(name);
}

/** Units of the slice fields. */
export const FIELD_UNITS = { phi: '1', u: 'dx/τ', velocity: 'dx/τ', pressure: 'η/τ', potential: 'kT/e', charge: 'e/dx³', ion_0: '1/dx³', ion_1: '1/dx³' };

/**
 * Whether a slice shows a signed quantity (diverging colour map centred on 0)
 * or a magnitude/density (sequential).  Velocity components, pressure,
 * potential and charge are signed; φ, |u| and ion concentrations are not.
 */
export function isSigned(field, component) {
  if (field === 'u' || field === 'velocity') return component !== undefined && component !== null && component !== 'mag';
  return field === 'pressure' || field === 'potential' || field === 'charge';
}
