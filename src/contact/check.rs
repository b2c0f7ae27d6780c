//! Whether the step resolves the contacts (for `dthsim check` and `dthsim run`).
//!
//! - Between two rigid masses (or a rigid mass and the rock): 50 steps per half period
//!   `pi sqrt(mu / k)` ([`ContactModel::suggested_max_dt_s`]).
//! - Between two rods (the string is one): a penalty spring `k` between the end nodes of the
//!   two meshes adds a mode of frequency `sqrt(k / mu)` with `mu` of the order of the end
//!   elements' mass. The rod-on-rod law `k_rod = 2 / (h_1/(E_1 A_1) + h_2/(E_2 A_2))`
//!   (docs/physics.md §7.2) puts that mode at the meshes' own highest frequencies (about
//!   `sqrt(3) / dt` at the Courant number `1/sqrt(2)`); a spring [`ROD_STIFFNESS_FACTOR`] times
//!   stiffer puts it at `omega dt > 5`, a period below 1.2 steps, which average acceleration
//!   neither resolves nor damps: the force rings and the contact chatters. Where the law is
//!   much softer, the spring's time constant `tau = Z_1 Z_2 / ((Z_1 + Z_2) k)` lengthens the
//!   pulse instead (not warned: it is resolved, only compliant).
//!
//! - An elastic striker on the string: the pulse's duration error on the mesh and its bound
//!   from the exact discrete interface problem ([`striker_duration_error`], docs/physics.md
//!   §7.2), and the striker's element count that meets the target ([`striker_elements`]).
//!
//! The run also counts the closings of each interface per blow and warns when one closes more
//! than [`super::model::MAX_CLOSINGS_PER_BLOW`] times in a blow.

use super::model::{ContactModel, StringEnd};
use super::spec::ContactSpec;

/// How much stiffer than the rod-on-rod law a rod contact may be before `check` and `run`
/// warn that the step does not resolve it (`omega dt` grows as its square root: 10 takes the
/// contact mode from about 1.7 to 5.5 rad per step).
pub const ROD_STIFFNESS_FACTOR: f64 = 10.0;

/// The duration target of an elastic striker's pulse against its closed form `2 L_s / a_s`
/// (relative; issue 17).
pub const STRIKER_DURATION_TARGET: f64 = 0.005;

/// Courant number of the striker's mesh when the mesh follows the step (`contact::body`).
const STRIKER_COURANT: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Points of the frequency integral of [`striker_release_delay`].
const RELEASE_POINTS: usize = 8192;

/// Delay of the half level of the striker's release front, in units of `h / a`, after it has
/// crossed `2 n` elements (down the striker and back) of a consistent-mass chain integrated
/// with average acceleration at the Courant number `courant` (docs/physics.md §7.2). A
/// component of frequency `W` travels with the numerical wavenumber `k_h(W)` (the exact
/// relation of `crate::discretisation::frequency_error`), so after the distance `D = 2 n h` it
/// lags by the phase `phi(W) = D (k_h - W / a)`; the unit step arrives as
/// `s(t') = 1/2 + (1/pi) int_0^{W_c} sin(W t' - phi(W)) / W dW` (`t'` after the exact arrival,
/// `W_c` the chain's cutoff, above which the waves are evanescent), and the delay is the first
/// `t'` with `s = 1/2`.
pub fn striker_release_delay(n: f64, courant: f64) -> f64 {
    let method = crate::solver::AlphaParams::of(crate::solver::Method::AverageAcceleration);
    let mass = crate::model::MassMatrix::Consistent;
    // theta = k h on (0, pi]; w = W h / a = theta (1 + e(theta))
    let pts: Vec<(f64, f64)> = (1..=RELEASE_POINTS)
        .map(|j| {
            let th = std::f64::consts::PI * j as f64 / RELEASE_POINTS as f64;
            let e =
                crate::discretisation::frequency_error(mass, &method, th, courant).unwrap_or(0.0);
            (th, th * (1.0 + e))
        })
        .collect();
    let d = 2.0 * n;
    let s = |t: f64| {
        let mut sum = 0.0;
        let mut w_prev = 0.0;
        for &(th, w) in &pts {
            let phi = d * (th - w);
            sum += (w * t - phi).sin() / w * (w - w_prev);
            w_prev = w;
        }
        0.5 + sum / std::f64::consts::PI
    };
    // the front spreads as (|c4| D)^(1/5) (e ~ c4 theta^4): scan from well ahead of it
    let width = (2e-3 * d).powf(0.2).max(1.0);
    let (mut lo, step) = (-10.0 * width, 0.05 * width);
    while s(lo + step) < 0.5 && lo < 20.0 * width {
        lo += step;
    }
    bisect(lo, lo + step, 40, |t| s(t) < 0.5)
}

/// The midpoint of `[lo, hi]` after `iters` halvings towards the point where `below` turns
/// false (`below(lo)` true, `below(hi)` false).
fn bisect(mut lo: f64, mut hi: f64, iters: usize, below: impl Fn(f64) -> bool) -> f64 {
    for _ in 0..iters {
        let mid = 0.5 * (lo + hi);
        if below(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Grid phases of the release (where `2 n / nu` falls between two steps) per mesh over which
/// [`striker_duration_error`] takes its bound.
const EDGE_PHASES: usize = 16;

/// Phases of the interface's ring at the release over which [`striker_duration_error`] takes
/// its bound: each mesh meets the release at another (`2 Omega / nu` mod `2 pi` apart, -0.3 rad
/// per element at `nu = 1/sqrt(2)`).
const RING_PHASES: usize = 128;

/// Elements of string beyond the striker's count in [`striker_edges`]: what the string's top
/// reflects returns `2 * 64 / nu` steps after the pulse has ended.
const EDGE_STRING_MARGIN: usize = 64;

/// Largest work (steps times nodes) of [`striker_force`]: about 0.5 s; the automatic mesh
/// takes 1.3e5, the cap [`EDGE_MAX_ELEMENTS`] at `nu = 1/sqrt(2)` 6e6.
const EDGE_MAX_WORK: f64 = 5e7;

/// Largest striker mesh [`striker_duration_error`] steps through (the cost grows as `n^2`);
/// beyond it the edges' part is that at this count plus the release front's growth.
const EDGE_MAX_ELEMENTS: usize = 1024;

/// Where the two edges of an elastic striker's pulse fall on the step grid: the crossings of
/// half the closed-form plateau (linear between samples) after the impact and after the closed
/// form's end `2 L_s / a`, in steps (docs/physics.md §7.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrikerEdges {
    /// The rise's half crossing after the impact, steps.
    pub rise_steps: f64,
    /// The fall's half crossing after `2 L_s / a`, steps.
    pub fall_steps: f64,
}

/// The rise's half crossing after the impact in steps, in closed form (docs/physics.md §7.2):
/// launched on a step, the striker's face and the string's end are joined by the rod-on-rod
/// spring `k` and the first step of average acceleration gives
/// `F_1 = k dt v / (1 + k dt^2 (g_1 + g_2) / 4)`, `g_i` the end value of
/// `(M + dt^2 K / 4)^(-1)` of each (semi-infinite) consistent-mass chain:
/// `g = 1 / (m_e (p + q r))`, `p = 1/3 + nu^2/4`, `q = 1/6 - nu^2/4`, `r` the decaying root of
/// `q r^2 + 2 p r + q = 0`. For the same material and element size on both sides
/// `F_1 / F = 2 nu / (1 + nu^2 / (2 (p + q r)))` whatever the impedance ratio, and the rise
/// crosses half the plateau at `1 / (2 F_1 / F)` steps (when `F_1 >= F / 2`, as from
/// `nu = 0.3`; `None` below).
pub fn striker_rise_steps(courant: f64) -> Option<f64> {
    let nu2 = courant * courant;
    let (p, q) = (1.0 / 3.0 + nu2 / 4.0, 1.0 / 6.0 - nu2 / 4.0);
    let r = if q == 0.0 {
        0.0
    } else {
        (-p + (p * p - q * q).sqrt()) / q
    };
    let f1 = 2.0 * courant / (1.0 + nu2 / (2.0 * (p + q * r)));
    (f1 >= 0.5).then(|| 0.5 / f1)
}

/// One consistent-mass chain of `elements` equal elements (element mass `m`, stiffness `m` in
/// units `h = a = 1`), node 0 at the interface, integrated with average acceleration.
struct Chain {
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    /// Predicted `u + dt v + dt^2 a / 4`.
    pred: Vec<f64>,
    /// The step's acceleration without the interface force (the solve's right-hand side before).
    free: Vec<f64>,
    /// Thomas factors of `M + dt^2 K / 4` (in units of `m`): `c'_i` and `1 / pivot_i`.
    sup: Vec<f64>,
    inv: Vec<f64>,
    /// The accelerations per unit force on node 0.
    col: Vec<f64>,
}

impl Chain {
    fn new(elements: usize, m: f64, v0: f64, courant: f64) -> Self {
        let nodes = elements + 1;
        let nu2 = courant * courant;
        let (p, q) = (1.0 / 3.0 + nu2 / 4.0, 1.0 / 6.0 - nu2 / 4.0);
        let (mut sup, mut inv) = (vec![0.0; nodes], vec![0.0; nodes]);
        for i in 0..nodes {
            let diag = if i == 0 || i == elements { p } else { 2.0 * p };
            let pivot = diag - if i == 0 { 0.0 } else { q * sup[i - 1] };
            inv[i] = 1.0 / pivot;
            sup[i] = q * inv[i];
        }
        let mut c = Self {
            u: vec![0.0; nodes],
            v: vec![v0; nodes],
            a: vec![0.0; nodes],
            pred: vec![0.0; nodes],
            free: vec![0.0; nodes],
            sup,
            inv,
            col: Vec::new(),
        };
        c.free[0] = 1.0 / m;
        c.solve();
        c.col = c.free.clone();
        c
    }

    /// `free <- (M + dt^2 K / 4)^(-1) free` in units of `m` (Thomas, `q` off the diagonal).
    fn solve(&mut self) {
        let nodes = self.free.len();
        let q = self.sup[0] / self.inv[0];
        let mut prev = 0.0;
        for i in 0..nodes {
            prev = (self.free[i] - q * prev) * self.inv[i];
            self.free[i] = prev;
        }
        for i in (0..nodes - 1).rev() {
            self.free[i] -= self.sup[i] * self.free[i + 1];
        }
    }

    /// Predicts the step: returns node 0's displacement at the step's end without a force.
    fn predict(&mut self, dt: f64) -> f64 {
        let beta = 0.25 * dt * dt;
        for i in 0..self.u.len() {
            self.pred[i] = self.u[i] + dt * self.v[i] + beta * self.a[i];
        }
        let last = self.u.len() - 1;
        for i in 0..=last {
            let left = if i == 0 {
                0.0
            } else {
                self.pred[i] - self.pred[i - 1]
            };
            let right = if i == last {
                0.0
            } else {
                self.pred[i] - self.pred[i + 1]
            };
            self.free[i] = -(left + right);
        }
        self.solve();
        self.pred[0] + beta * self.free[0]
    }

    /// Commits the step with the force `f` on node 0.
    fn commit(&mut self, dt: f64, f: f64) {
        let beta = 0.25 * dt * dt;
        for i in 0..self.u.len() {
            let a_new = self.free[i] + f * self.col[i];
            self.v[i] += 0.5 * dt * (self.a[i] + a_new);
            self.u[i] = self.pred[i] + beta * a_new;
            self.a[i] = a_new;
        }
    }
}

/// The interface's ringing mode of the striker's contact (docs/physics.md §7.2): two
/// consistent-mass chains of the same material and element size joined by the rod-on-rod
/// spring have one mode above the chains' cutoff `omega h / a = sqrt(12)`, trapped at the
/// interface (both sides evanescent, `u_j = U rho^j`, `-1 < rho < 0`). A chain's nodes obey
/// `rho + 1/rho = (12 - 4 w) / (6 + w)`, `w = (omega h / a)^2`, and its end node's dynamic
/// stiffness per element stiffness is `1 - rho - w (2 + rho) / 6`; the spring
/// `k = 2 / (1/k_1 + 1/k_2)` makes the interface condition `w (2 + rho) / 6 = 3 - rho`
/// whatever the impedance ratio. The launch (striker at `v`, string at rest) puts
/// `q' = phi^T M v0 / phi^T M phi` into it (normalised so that `q` is its force), and average
/// acceleration keeps it undamped at `Omega dt = 2 atan(omega dt / 2)` with amplitude `q' / omega`
/// (as the continuum would): relative to the plateau `3 (1 + rho)^2 / ((1 + rho + rho^2) omega)`.
/// Returns `(amplitude / plateau, Omega dt)`; at the Courant number `1/sqrt(2)`:
/// `omega h / a = 3.894`, `rho = -0.5826`, `0.1774` and `1.885` (3.33 steps per period).
pub fn striker_ring(courant: f64) -> (f64, f64) {
    let rho = |w: f64| {
        let s = (12.0 - 4.0 * w) / (6.0 + w);
        0.5 * (s + (s * s - 4.0).max(0.0).sqrt())
    };
    let f = |w: f64| w * (2.0 + rho(w)) / 6.0 - (3.0 - rho(w));
    // f(12) = -2, f grows without bound
    let w = bisect(12.0, 1e4, 200, |w| f(w) < 0.0);
    let (r, omega) = (rho(w), w.sqrt());
    let amplitude = 3.0 * (1.0 + r) * (1.0 + r) / ((1.0 + r + r * r) * omega);
    (amplitude, 2.0 * (0.5 * omega * courant).atan())
}

/// The contact force of an elastic striker of `n` elements on a string of the same material
/// and element size, impedance ratio `ratio = Z_s / Z`, Courant number `courant`, rod-on-rod
/// contact held closed, launched touching the string on a step (docs/physics.md §7.2), relative
/// to the closed-form plateau, at the steps `0, 1, ...` to `2 n / nu + 16`: the exact discrete
/// interface problem, stepped. Both chains are consistent-mass with average acceleration (units
/// `h = a = 1`, string element mass 1, striker `ratio`, `dt = nu`), the spring
/// `k = 2 ratio / (1 + ratio)` solved with the step as the contact model does; the string has
/// `n + 64` elements, so nothing its top reflects returns before the fall. `None` for a Courant
/// number or ratio not positive and finite, or where the steps times the nodes exceed
/// `EDGE_MAX_WORK`.
pub fn striker_force(n: usize, courant: f64, ratio: f64) -> Option<Vec<f64>> {
    let valid = |x: f64| x.is_finite() && x > 0.0;
    let steps_f = (2.0 * n as f64 / courant).ceil() + 16.0;
    let nodes = (2 * n + EDGE_STRING_MARGIN + 2) as f64;
    if !valid(courant) || !valid(ratio) || steps_f * nodes > EDGE_MAX_WORK {
        return None;
    }
    let dt = courant;
    let mut striker = Chain::new(n, ratio, 1.0, courant);
    let mut string = Chain::new(n + EDGE_STRING_MARGIN, 1.0, 0.0, courant);
    let k = 2.0 * ratio / (1.0 + ratio);
    let plateau = ratio / (1.0 + ratio);
    let beta = 0.25 * dt * dt;
    let steps = steps_f as usize;
    let mut out = Vec::with_capacity(steps + 1);
    out.push(0.0);
    for _ in 1..=steps {
        // compression after the step, affine in the force: d = d0 - F beta (c_s + c)
        let d0 = striker.predict(dt) - string.predict(dt);
        let f = k * d0 / (1.0 + k * beta * (striker.col[0] + string.col[0]));
        striker.commit(dt, -f);
        string.commit(dt, f);
        out.push(f / plateau);
    }
    Some(out)
}

/// The edges of the sampled force `force` (relative to the plateau, [`striker_force`]) whose
/// interface ring ([`striker_ring`], `(amplitude, Omega dt)`) is moved by the phase `shift`
/// after the pulse's middle (the release meets it at another phase; the impact does not):
/// the half crossings, linear between samples, of `max(F_k + A (sin(k W + shift) - sin(k W)),
/// 0)` (an open contact carries nothing; before the fall's crossing every sample is above half,
/// so the contact is closed and the linear history holds), after the impact and after
/// `2 n / nu` steps (`end`). `None` without both crossings.
fn edges_of(force: &[f64], ring: (f64, f64), shift: f64, end: f64) -> Option<StrikerEdges> {
    let (amp, w) = ring;
    let sample = |k: usize| {
        let kw = k as f64 * w;
        let moved = if 2.0 * k as f64 > end { shift } else { 0.0 };
        (force[k] + amp * ((kw + moved).sin() - kw.sin())).max(0.0)
    };
    let t = |k: usize| {
        let (f0, f1) = (sample(k - 1), sample(k));
        (k - 1) as f64 + (0.5 - f0) / (f1 - f0)
    };
    let up = (1..force.len()).find(|&k| sample(k) >= 0.5)?;
    let down = (up..force.len()).find(|&k| sample(k) < 0.5)?;
    Some(StrikerEdges {
        rise_steps: t(up),
        fall_steps: t(down) - end,
    })
}

/// The edges of the pulse of an elastic striker of `n` elements (see [`striker_force`]): the
/// crossings of half the closed-form plateau, linear between samples as in tests/striker.rs,
/// after the impact and after `2 L_s / a`, in steps. `None` if the force never crosses it (not
/// from `n >= 1` at `nu` in `[0.3, 1]`) or is not stepped ([`striker_force`]).
pub fn striker_edges(n: usize, courant: f64, ratio: f64) -> Option<StrikerEdges> {
    let force = striker_force(n, courant, ratio)?;
    edges_of(&force, (0.0, 0.0), 0.0, 2.0 * n as f64 / courant)
}

/// The duration error of an elastic striker's pulse (docs/physics.md §7.2), relative to
/// `2 L_s / a`, from [`striker_edges`] and [`striker_release_delay`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrikerError {
    /// On this mesh: `(fall - rise) nu / (2 n)` (the duration is `2 n / nu` steps).
    pub predicted: f64,
    /// The bound `check` tests: `B nu / (2 n)`, `B` the largest `|fall - rise|` in steps over
    /// the grid's and the ring's phase at the release.
    pub bound: f64,
    /// The release front's dispersion delay over `2 L_s` (`t_r`), relative.
    pub release: f64,
    /// This mesh's edges.
    pub edges: StrikerEdges,
}

/// The largest `|fall - rise|` in steps of the striker's pulse with `n` elements over where
/// the release returns between two steps ([`EDGE_PHASES`] Courant numbers putting `2 n / nu`
/// at phases `(j + 1/2) / EDGE_PHASES` past the step before `2 n / courant`) and over the phase
/// of the interface's ring at the release ([`RING_PHASES`] shifts): the neighbouring meshes
/// meet the release at other phases of both.
fn striker_edge_envelope(n: usize, courant: f64, ratio: f64) -> Option<f64> {
    let x = (2.0 * n as f64 / courant).floor();
    let mut worst = 0.0f64;
    for j in 0..EDGE_PHASES {
        let nu = 2.0 * n as f64 / (x + (j as f64 + 0.5) / EDGE_PHASES as f64);
        let force = striker_force(n, nu, ratio)?;
        let ring = striker_ring(nu);
        let end = 2.0 * n as f64 / nu;
        for i in 0..RING_PHASES {
            let shift = std::f64::consts::TAU * i as f64 / RING_PHASES as f64;
            let e = edges_of(&force, ring, shift, end)?;
            worst = worst.max((e.fall_steps - e.rise_steps).abs());
        }
    }
    Some(worst)
}

/// The relative duration error of the pulse of an elastic striker with `n` elements at the
/// Courant number `courant`, impedance ratio `ratio = Z_s / Z` (the string's bottom elements of
/// the striker's material and size): on this mesh, and bounded over the grid phase and the
/// interface's ringing (docs/physics.md §7.2). Beyond `EDGE_MAX_ELEMENTS` the bound's steps
/// are those at the cap plus the release front's growth `t_r(n) - t_r(cap)` (the interface
/// and the grid are local). `None` if an edge is not found.
pub fn striker_duration_error(n: usize, courant: f64, ratio: f64) -> Option<StrikerError> {
    let n = n.max(1);
    let n_run = n.min(EDGE_MAX_ELEMENTS);
    let release_steps = |m: usize| striker_release_delay(m as f64, courant) / courant;
    let per_step = courant / (2.0 * n as f64);
    let mut envelope = striker_edge_envelope(n_run, courant, ratio)?;
    let edges = if n_run < n {
        envelope += release_steps(n) - release_steps(n_run);
        let e = striker_edges(n_run, courant, ratio)?;
        let growth = release_steps(n) - release_steps(n_run);
        StrikerEdges {
            rise_steps: e.rise_steps,
            fall_steps: e.fall_steps + growth,
        }
    } else {
        striker_edges(n, courant, ratio)?
    };
    let predicted = (edges.fall_steps - edges.rise_steps) * per_step;
    Some(StrikerError {
        predicted,
        bound: (envelope * per_step).max(predicted.abs()),
        release: release_steps(n) * per_step,
        edges,
    })
}

/// The fewest elements over a striker whose bounded duration error
/// ([`striker_duration_error`], at the Courant number `1/sqrt(2)` of a mesh that follows the
/// step, equal impedances) is within [`STRIKER_DURATION_TARGET`] there and on the next
/// `COUNT_MARGIN` = 4 counts (the sampled bound is not monotone to a few tenths of a percent:
/// where the fall's first crossing jumps between samples, the sampling meets it or not).
/// The bound's steps `B(n)` grow slowly with `n` (the release front's `n^(1/5)`): the fixed
/// point `n = ceil(B(n) nu / (2 target))`, reached from below in a few iterations, starts a scan
/// from a little below it.
///
/// The count depends on the constants of this module only, and computing it steps the
/// interface over many meshes and phases (about 0.5 s of every striker run and check): it is
/// [`STRIKER_ELEMENTS`], which the unit tests
/// `the_striker_count_is_the_fewest_that_meets_the_target` and
/// `the_striker_count_is_the_computed_one` recompute.
pub fn striker_elements() -> usize {
    STRIKER_ELEMENTS
}

/// The striker's element count of [`striker_elements`], as `striker_elements_uncached`
/// computes it.
pub const STRIKER_ELEMENTS: usize = 133;

/// Counts after the striker's count over which its bound must also meet the target.
#[cfg(test)]
const COUNT_MARGIN: usize = 4;

#[cfg(test)]
fn striker_elements_uncached() -> usize {
    let nu = STRIKER_COURANT;
    let bound_steps = |n: usize| striker_edge_envelope(n, nu, 1.0).unwrap_or(f64::INFINITY);
    let meets = |n: usize| bound_steps(n) * nu / (2.0 * n as f64) <= STRIKER_DURATION_TARGET;
    let mut n = 16;
    for _ in 0..20 {
        let next = (bound_steps(n) * nu / (2.0 * STRIKER_DURATION_TARGET)).ceil();
        if !next.is_finite() || next as usize <= n {
            break;
        }
        n = (next as usize).min(EDGE_MAX_ELEMENTS);
    }
    let mut m = n.saturating_sub(n / 16).max(1);
    while m < EDGE_MAX_ELEMENTS && !(m..=m + COUNT_MARGIN).all(meets) {
        m += 1;
    }
    m
}

/// For an elastic striker on the string: the largest element size of the striker (and of the
/// string's bottom, of the same material) and the largest step that [`striker_elements`] asks
/// for, `(h, dt)` in m and s (`None` for a rigid striker or another train). The striker's mesh
/// follows the step at the Courant number `1/sqrt(2)`, so `dt = h / (sqrt(2) a_s)`.
pub fn striker_advice(spec: &ContactSpec) -> Option<(f64, f64)> {
    if !spec.string_load.is_striker() {
        return None;
    }
    match spec.piston {
        super::spec::BodySpec::Rod {
            length_m,
            density_kg_m3,
            youngs_modulus_pa,
            ..
        } => {
            let h = length_m / striker_elements() as f64;
            let a = (youngs_modulus_pa / density_kg_m3).sqrt();
            Some((h, STRIKER_COURANT * h / a))
        }
        super::spec::BodySpec::Rigid { .. } => None,
    }
}

/// The striker's mesh at step `dt_s`: `(elements, courant)` (`None` for a rigid striker or
/// another train): its own count if given, else the count that follows the step.
pub fn striker_mesh(spec: &ContactSpec, dt_s: f64) -> Option<(usize, f64)> {
    if !spec.string_load.is_striker() {
        return None;
    }
    match spec.piston {
        super::spec::BodySpec::Rod {
            length_m,
            density_kg_m3,
            youngs_modulus_pa,
            elements,
            ..
        } => {
            let a = (youngs_modulus_pa / density_kg_m3).sqrt();
            let n = elements.unwrap_or_else(|| {
                ((length_m / (std::f64::consts::SQRT_2 * a * dt_s)).round() as usize)
                    .clamp(1, 100_000)
            });
            Some((n, a * dt_s * n as f64 / length_m))
        }
        super::spec::BodySpec::Rigid { .. } => None,
    }
}

/// The warnings about the contacts' resolution at step `dt_s` (empty if resolved or if the
/// model cannot be built: its error is reported elsewhere); the rigid-body criterion only with
/// `include_rigid` (`run` checks that one before it starts).
pub fn resolution_warnings(
    spec: &ContactSpec,
    dt_s: f64,
    end: Option<StringEnd>,
    include_rigid: bool,
) -> Vec<String> {
    let built = match end {
        Some(e) => ContactModel::for_string(spec, dt_s, e),
        None => ContactModel::new(spec, dt_s),
    };
    let Ok(m) = built else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let Some(dt_max) = m.suggested_max_dt_s().filter(|_| include_rigid) {
        if dt_s > dt_max {
            out.push(format!(
                "dt = {dt_s:e} s resolves the stiffest rigid-body contact with fewer than 50 steps per half period; use integration.dt_s <= {dt_max:e} s"
            ));
        }
    }
    for (iface, k, k_rod) in m.unresolved_rod_contacts(end) {
        let name = if spec.string_load.is_striker() && iface == super::Interface::BitString {
            "striker-string"
        } else {
            iface.name()
        };
        out.push(format!(
            "the {name} contact (rod on rod) has k = {k:e} N/m, {:.0} times the rod-on-rod law's {k_rod:.4e} N/m (more than {ROD_STIFFNESS_FACTOR}): the step dt = {dt_s:e} s does not resolve its mode, the force rings and the contact chatters; leave stiffness_n_m out to use the rod-on-rod law",
            k / k_rod
        ));
    }
    out
}

/// The lines `dthsim check` prints about the contacts at step `dt_s`: the stiffnesses in use
/// and, prefixed `warning: `, what [`resolution_warnings`] finds.
pub fn check_lines(spec: &ContactSpec, dt_s: f64, end: Option<StringEnd>) -> Vec<String> {
    let built = match end {
        Some(e) => ContactModel::for_string(spec, dt_s, e),
        None => ContactModel::new(spec, dt_s),
    };
    let mut out = Vec::new();
    match &built {
        Ok(m) => {
            let (k_pb, k_s) = m.stiffnesses_n_m();
            let string_side = if spec.string_load.is_striker() {
                "striker-string"
            } else {
                "bit-string"
            };
            let mut parts = Vec::new();
            if !spec.string_load.is_striker() {
                parts.push(format!("piston-bit {k_pb:.4e} N/m"));
            }
            if let Some(k) = k_s {
                parts.push(format!("{string_side} {k:.4e} N/m"));
            }
            out.push(format!("contact stiffnesses in use: {}", parts.join(", ")));
            match m.suggested_max_dt_s() {
                Some(dt_max) => out.push(format!(
                    "contact time step: dt = {dt_s:.4e} s, at most {dt_max:.4e} s for 50 steps per half period of the stiffest rigid-body contact: {}",
                    if dt_s <= dt_max { "met" } else { "NOT met" }
                )),
                None => out.push(format!(
                    "contact time step: dt = {dt_s:.4e} s (no contact between rigid bodies; rod contacts are checked against the rod-on-rod law)"
                )),
            }
        }
        Err(e) => out.push(format!("warning: the contact model cannot be built: {e}")),
    }
    if let (Some((h, dt_max)), Some((n, courant))) =
        (striker_advice(spec), striker_mesh(spec, dt_s))
    {
        let h_string = end.map_or(f64::INFINITY, |e| e.element_m);
        let ratio = striker_impedance_n_s_m(spec)
            .zip(end)
            .map_or(1.0, |(z_s, e)| z_s / e.impedance_n_s_m);
        out.push(striker_line(n, courant, ratio, h_string, dt_max, h));
    }
    out.extend(
        resolution_warnings(spec, dt_s, end, true)
            .into_iter()
            .map(|w| format!("warning: {w}")),
    );
    out
}

/// `Z_s = A sqrt(E rho)` of an elastic striker, N s/m.
fn striker_impedance_n_s_m(spec: &ContactSpec) -> Option<f64> {
    match spec.piston {
        super::spec::BodySpec::Rod {
            area_m2,
            density_kg_m3,
            youngs_modulus_pa,
            ..
        } => Some(area_m2 * (youngs_modulus_pa * density_kg_m3).sqrt()),
        super::spec::BodySpec::Rigid { .. } => None,
    }
}

/// The `check` line of the striker's pulse: the predicted duration error, its bound over the
/// grid phase and their derived parts (docs/physics.md §7.2).
fn striker_line(n: usize, courant: f64, ratio: f64, h_string: f64, dt_max: f64, h: f64) -> String {
    let head = format!(
        "striker pulse: {n} elements over the striker (Courant number {courant:.4}, Z_s / Z = {ratio:.4}), string's bottom elements h = {h_string:.5e} m"
    );
    let Some(e) = striker_duration_error(n, courant, ratio) else {
        return format!("{head}: the pulse's edges are not derived on this mesh (the force does not cross half the plateau, or stepping the interface would take over {EDGE_MAX_WORK:e} node-steps at this Courant number): NOT met (use {} elements over the striker: dt <= {dt_max:.5e} s, string elements h <= {h:.5e} m)", striker_elements());
    };
    let met = e.bound <= STRIKER_DURATION_TARGET;
    let release_steps = e.release * 2.0 * n as f64 / courant;
    let (amp, w) = striker_ring(courant);
    format!(
        "{head}: predicted duration error {:+.3} % (rise {:.3} dt after the impact: the rod-on-rod spring's first step; fall {:.3} dt after 2 L_s / a: the release front's dispersion over 2 L_s {release_steps:.3} dt, the interface and its ring ({:.1} % of the plateau, {:.2} steps per period) {:+.3} dt), <= {:.3} % over the phases of the step grid and of the ring at the release, target {:.1} %: {}",
        100.0 * e.predicted,
        e.edges.rise_steps,
        e.edges.fall_steps,
        100.0 * amp,
        std::f64::consts::TAU / w,
        e.edges.fall_steps - release_steps,
        100.0 * e.bound,
        100.0 * STRIKER_DURATION_TARGET,
        if met {
            "met".to_string()
        } else {
            format!(
                "NOT met (use {} elements over the striker: dt <= {dt_max:.5e} s, string elements h <= {h:.5e} m)",
                striker_elements()
            )
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rise's closed form is the stepped interface's first step: the finite chains differ
    /// from the semi-infinite ones by `r^(2 n)` (`|r| <= 0.14` from `nu = 0.5`, `n = 16`:
    /// below 1e-13) and the two evaluations by round-off, so they agree within 1e-12 steps,
    /// whatever the impedance ratio.
    #[test]
    fn the_rise_in_closed_form_is_the_stepped_one() {
        for nu in [0.5, std::f64::consts::FRAC_1_SQRT_2, 0.9, 1.0] {
            let closed = striker_rise_steps(nu).expect("F_1 above half the plateau");
            for ratio in [0.5, 1.0, 2.0] {
                let stepped = striker_edges(16, nu, ratio).expect("edges").rise_steps;
                assert!(
                    (closed - stepped).abs() <= 1e-12,
                    "nu = {nu}, ratio {ratio}: {closed} vs {stepped}"
                );
            }
        }
        let at = striker_rise_steps(std::f64::consts::FRAC_1_SQRT_2).expect("a rise");
        assert!((at - 0.547_202_558).abs() <= 1e-9, "{at}");
    }

    /// The interface's ring in closed form is the plateau's ripple: removing it from the
    /// stepped force leaves the smooth part, whose deviation from the plateau on the middle
    /// half of the pulse (the impact front's tail) is what remains. A wrong amplitude by `d`
    /// would leave `d A`, a wrong `Omega dt` by `e` up to `A k e` at step `k`: the tolerance
    /// `A / 20` tests the amplitude to 5 % and `Omega dt` to `0.05 / k_max` rad (2e-4 at
    /// `n = 96`), against a ripple of `A = 0.177` before.
    #[test]
    fn the_ring_in_closed_form_is_the_plateaus_ripple() {
        let nu = std::f64::consts::FRAC_1_SQRT_2;
        let (amp, w) = striker_ring(nu);
        assert!(
            (amp - 0.1774).abs() < 1e-4 && (w - 1.8853).abs() < 1e-4,
            "{amp} {w}"
        );
        for ratio in [0.5, 1.0] {
            let n = 96;
            let f = striker_force(n, nu, ratio).expect("a force");
            let end = 2.0 * n as f64 / nu;
            let (lo, hi) = ((0.25 * end) as usize, (0.75 * end) as usize);
            let (mut raw, mut left) = (0.0f64, 0.0f64);
            for (k, x) in f.iter().enumerate().take(hi).skip(lo) {
                raw = raw.max((x - 1.0).abs());
                left = left.max((x - 1.0 - amp * (k as f64 * w).sin()).abs());
            }
            assert!(raw > 0.9 * amp, "ratio {ratio}: ripple {raw}");
            assert!(left <= amp / 20.0, "ratio {ratio}: {left} left of {raw}");
        }
    }

    /// The count is the fewest whose bound meets the target there and on the next counts (the
    /// scan could start above it if the fixed point overshot).
    #[test]
    fn the_striker_count_is_the_fewest_that_meets_the_target() {
        let n = striker_elements();
        let bound = |m: usize| {
            striker_duration_error(m, STRIKER_COURANT, 1.0)
                .expect("edges")
                .bound
        };
        for m in n..=n + COUNT_MARGIN {
            assert!(
                bound(m) <= STRIKER_DURATION_TARGET,
                "{n}: {m}: {}",
                bound(m)
            );
        }
        // one fewer: the target is missed there or on one of its next counts
        let fewer = (n - 1..n + COUNT_MARGIN).map(bound).fold(0.0, f64::max);
        assert!(fewer > STRIKER_DURATION_TARGET, "{n}: {fewer}");
    }

    /// The constant is what the scan computes.
    #[test]
    fn the_striker_count_is_the_computed_one() {
        assert_eq!(striker_elements_uncached(), STRIKER_ELEMENTS);
    }

    /// Courant numbers and ratios the interface cannot be stepped at give no force (no
    /// allocation from an unbounded count).
    #[test]
    fn the_stepped_interface_refuses_what_it_cannot_step() {
        assert!(striker_force(133, 1e-9, 1.0).is_none());
        assert!(striker_force(133, f64::NAN, 1.0).is_none());
        assert!(striker_force(133, 0.7, 0.0).is_none());
        assert!(striker_edges(133, -1.0, 1.0).is_none());
        assert!(striker_duration_error(100_000, 1e-9, 1.0).is_none());
        assert!(striker_force(133, 0.7, 1.0).is_some());
    }

    /// Beyond the stepped cap the bound continues from the cap's with the release front's
    /// growth: it keeps falling, and its steps exceed the cap's.
    #[test]
    fn the_bound_beyond_the_cap_continues_the_stepped_one() {
        let nu = STRIKER_COURANT;
        let at_cap = striker_duration_error(EDGE_MAX_ELEMENTS, nu, 1.0).expect("edges");
        let beyond = striker_duration_error(2 * EDGE_MAX_ELEMENTS, nu, 1.0).expect("edges");
        assert!(beyond.bound < at_cap.bound);
        assert!(2.0 * beyond.bound > at_cap.bound);
    }
}
