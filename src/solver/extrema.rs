//! Per-blow-period probe extrema exact to the integration step, however sparse the output
//! samples (the stress envelope is in `super::envelope`; `docs/physics.md` §6 "Finite elements and
//! time integration": the Newmark recurrence of one mode).
//!
//! A blow period `k` covers the steps with `t_n = n dt` in `[k T, (k + 1) T)`, or with
//! `[blow_timing]` the steps from blow `k`'s start to the next blow's (the prescribed train's
//! blow times, known before the loop; a contact model's launches, told as they happen). For
//! each period and probe the tracker records `max_n sigma_p(t_n)` and `min_n sigma_p(t_n)`
//! over *every* step of the period, with their times.
//!
//! * Where the engine steps (physical formulation; modal while the force acts, contact, the
//!   alpha methods) the probe stresses are evaluated at every step.
//! * Where the modal engine jumps over a force-free interval of `m <= M` steps (`M` = the
//!   sample stride), mode `j` follows the affine recurrence `z_{i+1} = G_j z_i + h_j`; with
//!   complex eigenvalues `lambda = rho e^{+-i theta}` its displacement is
//!   `u_i = u_eq + Re(C_j lambda^i)`, `u_eq = f_j / k_j`, and `g_j(s) = u_eq + Re(C_j lambda^s)`
//!   interpolates it for real `s`, with `|d^n g_j / ds^n| <= |C_j| |ln lambda|^n`,
//!   `|ln lambda|² = ln² rho + theta²`. `|C_j|` only decays while the force is zero
//!   (`rho <= 1`): `|C_j(s + n)| = |C_j(s)| rho_j^n` (with real eigenvalues `|A| l1^n + |B|
//!   l2^n <= (|A| + |B|) max |l|^n`), so `|C_j|` at the start of a force-free stretch bounds
//!   it over the stretch, and `|C_j| rho_j^n` from `n` steps in on. Every sum of `|r_j|
//!   |C_j|` below (`E_L`, `A`, `D_H`, `W_B`) is taken at the stretch start per group of
//!   consecutive modes (4 in the low part, 12 in the high) and decayed with the group's
//!   largest `rho` ([`DECAY_EVERY`] sample strides apart, at a jump's start; each listed
//!   interval keeps the sums of its start): with modal damping 0.001 a high mode's
//!   amplitude falls by `e^-0.24` to `e^-1.4` every 1,000 steps, and the block sums of the
//!   main job cost half as much (cachegrind).
//!   The probe stress `sigma = sum_j r_j u_j` (`r`: the probe's stress row) is split at the
//!   first mode with `M |ln lambda| >= 4.4` into a low part `L` and a high part `H`:
//!   - `L`: the cubic Hermite interpolant of `sigma_L` from its values and its `s`-derivatives
//!     `sum_L r_j g_j'` at both ends (the derivative of mode `j` is a fixed linear form of its
//!     `(u, v)`: `g'(0) = x0 ln rho - theta Im(C)`, `Im(C) = (x0 Re lambda - x1) / Im lambda`),
//!     whose exact range over the interval is computed (roots of its derivative), widened by
//!     the Hermite remainder `E_L = m^4 / 384 sum_L |r_j| |C_j| |ln lambda_j|^4`; the undamped
//!     rigid-body mode is exactly quadratic (remainder 0).
//!   - `H`: `sigma_H` (its end values are `sigma - sigma_L`) lies within
//!     `sum_H r_j u_eq,j +- A`, `A = sum_H |r_j| |C_j|`, and within `D_H = sum_H |r_j| |C_j|
//!     min(2, M² |ln lambda|² / 8)` of its chord (linear interpolation error); the tighter of
//!     the two is used. `A` is replaced by block envelopes where it is smaller: for blocks `B`
//!     of 16 consecutive high modes with centre `c`, `S_B(q) = sum_B r_j C_j lambda_j^q`
//!     (complex phasors, `Im C = (x0 Re lambda - x1) / Im lambda`, known at the ends) obeys
//!     `|S_B(q)| <= g_B (|S_B(a)| + q W_B)` and the same from the other end, with
//!     `W_B = sum_B |r_j| |C_j| |mu_j|`, `mu_j = ln lambda_j - ln lambda_c`, `|C_j|` at the
//!     stretch start and `g_B = rho_min^-M` (the backward growth), since
//!     `|lambda_j^q - lambda_c^q| <= q |mu_j|` inside the unit circle (the per-mode `|mu_j|`,
//!     not the block's largest: on evenly spaced frequencies it halves the growth, and the
//!     main job's block sums fell from 39.3k to 24.5k); so
//!     `|sigma_H - sum_H r u_eq| <= sum_B g_B (|S_B(a)| + |S_B(b)| + m W_B) / 2`. The
//!     block sums (three dots over the high modes) are taken at an end only when the bound
//!     without them could beat the period's extremum so far or a hint (the previous
//!     period's extrema pulled 10 % into their range), and only where the interval's start
//!     has none of its own (so every interval has them at one end at least, and the next
//!     starts from them: at the free ends the bound beats the extremum so far at nearly
//!     every interval for half a period, and the block sums there were the tracker's
//!     largest cost on the 60 m string); with one end alone the bound is
//!     `sum_B g_B |S_B(a)| + m W_B`, and an end without block sums takes the last ones
//!     of the stretch, at `s <= a`, grown to it: `sum_B g_B |S_B(s)| + (a - s) W_B`.
//!     Once the phasor slots are taken ([`PH_SLOTS`]) no end takes block sums until the
//!     next flush. The hint decides only the work, not the result. The low parts of all
//!     probes come from one pass over the state per four probes' rows (the state read, and
//!     the derivative's per-mode form `du_j x_j + dv_j v_j` formed, once for the four), and
//!     the block sums four blocks to a register (`super::extrema_kernels`) from
//!     single-precision copies of the three rows (products and sums in double precision);
//!     what the rows' rounding changes is bounded per mode, `|Re S| + |Im S|` by
//!     `kap_j |C_j|`, `kap_j = |dr_j| + |dra_j| + |drb_j| (1 + |a_j|) / |b_j|` (the rows'
//!     rounding errors, `|x| <= |C|`, `|v| <= |C| (1 + |a|) / |b|` from
//!     `Im C = a x + b v`), and `sum_B g_B sum_B kap_j |C_j|` is added to every block sum and
//!     to the error of the rotated phasors below. (Blocks of 16 rather than 64 modes:
//!     `W_B` is four times smaller, so the bound from earlier block sums stays tight over
//!     several intervals; the probes at the free ends, whose stress is near zero between
//!     blows and whose every interval is a candidate, take block sums a third as often.)
//!
//!   Modes with real eigenvalues (overdamped) go to `H` with `|C| = |A| + |B|` of
//!   `u_i - u_eq = A lambda_1^i + B lambda_2^i`; a mode without a bound (`k_j = 0` with damping,
//!   a double real root, `|lambda| > 1`) makes the bound infinite (every interval refined).
//!   An interval whose bound cannot beat the period's extremum is skipped. The others are
//!   listed (start step, length, bound) and refined when the period ends, against the
//!   extrema of every sample and stepped step of the whole period, largest possible excess
//!   first. At each interior step `q` the high part is bounded as above but at that step
//!   (amplitude, chord `(1 - q/m) H(a) + (q/m) H(b) +- D_H`, blocks `min(E_a + q g W,
//!   E_b + (m - q) g W)`), and where the block sums of an end kept their phasors
//!   `S_B` (the kernel writes them; up to [`PH_SLOTS`] ends between flushes), by the rotated
//!   phasors of the nearer end: `|sigma_H(a + q) - sum_H r u_eq - Re sum_B lambda_c^q
//!   S_B(a)| <= q sum_B g_B W_B` (and from `b` with `lambda_c^-(m - q)`), which
//!   keeps the cancellation *between* blocks that the moduli lose (at the string's free-end
//!   probes the moduli sum to 10 MPa where the high part is 0.1 MPa). First a probe is
//!   dropped from the interval when no step can beat its extrema with the low part's cubic
//!   Hermite interpolant there widened by its remainder at the step, `16 E_L q² (m - q)² /
//!   m^4`; for the probes left the low modes alone (`0..nl`) are rebuilt at the interval's
//!   start from the state at the start of its stretch by powers `G^(2^l)` of the one-step
//!   map and stepped over the interval, which gives the low part exactly at every step.
//!   Only the steps whose bound (exact low part plus the high part's bound there) still
//!   beats a probe's extremum are evaluated exactly, for those probes: the one whose bound
//!   exceeds its probe's extremum most (relative to the range) first, and the others only if
//!   their bound still beats the extrema it may have raised (on the main job 1,532 steps
//!   with block sums at both ends where they pay, 1,945 with them at one end, 2,775 without
//!   the decay, 10,601 in step order without it). A value comes from the
//!   modes' complex phasors (`super::phasor`): `C_j` at the stretch start, moved to `D_j =
//!   C_j lambda_j^a` at an anchor `a` at or before the first candidate step by one product
//!   per nonzero digit of the offset (base 32; from the anchor before when that takes fewer,
//!   and among the steps whose 32 powers cover the candidates the one that takes the fewest),
//!   and then one pass `sum_j r_j Re(D_j lambda_j^q)` per probe and step `a + q`, `q < 32`;
//!   no state is advanced (the modes that are no phasor, such as the rigid-body one, by
//!   their maps' powers; those maps' powers are kept for the low modes and the modes that
//!   are no phasor alone). The power tables of the digits above the first are built as
//!   offsets first need them.
//!   Skipped intervals cannot hold the extremum, so the result is the extremum over every
//!   step (to the rounding of the recurrence, ~1e-13 relative; the bound carries a 1e-9
//!   relative margin; a value's last bits depend on the anchor it was taken from, so a
//!   change in the refinement's order can move an extremum by an ulp). An interval that
//!   crosses a period boundary is refined at once, every step from the phasors.
//!   [`verify_extrema_bounds`] makes every interval refined at every step (the state
//!   stepped by the maps' powers over every mode, built for it) and each step checked
//!   against the interval's bound, its per-step bound, its Hermite pre-check bound and the
//!   phasors' value (to the rounding margin) (`RunStats::extrema_bound_checks`,
//!   `extrema_bound_violations`; `tests/extrema.rs`).
//!
//! The stress envelope along the string is in `super::envelope`.

use std::sync::atomic::{AtomicBool, Ordering};

use super::driver::dot4;
use super::extrema_kernels::{block_sum, BlockRows, LowForms, BLOCK};
use super::phasor::{eigenvalue, Phasors};

/// Per-probe extrema of one blow period (the `/extrema` message).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExtremaRecord {
    /// End of the period (or of the run, for the last partial period), s.
    pub t_s: f64,
    /// Start of the period, s.
    pub period_start_s: f64,
    /// Index of the period (0-based).
    pub period: u64,
    /// Largest stress per probe over every step of the period, Pa.
    pub max_stress_pa: Vec<f64>,
    /// Smallest stress per probe, Pa.
    pub min_stress_pa: Vec<f64>,
    /// Time of each maximum, s.
    pub t_max_s: Vec<f64>,
    /// Time of each minimum, s.
    pub t_min_s: Vec<f64>,
    /// Steps of the interior of jumped intervals that were evaluated (refinement cost).
    pub refined_steps: u64,
}

impl ExtremaRecord {
    /// How far a bound `(hi, lo)` of probe `p` reaches beyond its extrema so far, relative to
    /// their range (at least 1 Pa): the order in which the refinement tries candidates.
    fn excess(&self, p: usize, hi: f64, lo: f64) -> f64 {
        let (x, n) = (self.max_stress_pa[p], self.min_stress_pa[p]);
        let scale = (x - n).abs().max(1.0);
        ((hi - x) / scale).max((n - lo) / scale)
    }
}

/// Checks every interval's bound when set (read when a tracker is built).
static VERIFY: AtomicBool = AtomicBool::new(false);

/// A check of the bound for tests: when `on`, trackers built afterwards refine *every*
/// jumped interval and count the steps whose stress lies outside the interval's bound
/// (`RunStats::extrema_bound_checks`, `RunStats::extrema_bound_violations`). Slow.
pub fn verify_extrema_bounds(on: bool) {
    VERIFY.store(on, Ordering::Relaxed);
}

/// One mode's force-free affine map `u' = uu u + uv v + u1`, `v' = vu u + vv v + v1`.
#[derive(Debug, Clone, Copy, Default)]
struct ModeMap {
    uu: f64,
    uv: f64,
    u1: f64,
    vu: f64,
    vv: f64,
    v1: f64,
}

impl ModeMap {
    /// One Newmark step of `q'' + c q' + k q = f` (unit mass) with zero bottom force.
    fn newmark(k: f64, c: f64, f: f64, beta: f64, gamma: f64, dt: f64) -> Self {
        let step = |u: f64, v: f64, one: f64| {
            let a0 = one * f - k * u - c * v;
            let us = u + dt * v + dt * dt * (0.5 - beta) * a0;
            let vs = v + dt * (1.0 - gamma) * a0;
            let a1 = (one * f - k * us - c * vs) / (1.0 + gamma * dt * c + beta * dt * dt * k);
            (us + beta * dt * dt * a1, vs + gamma * dt * a1)
        };
        let (uu, vu) = step(1.0, 0.0, 0.0);
        let (uv, vv) = step(0.0, 1.0, 0.0);
        let (u1, v1) = step(0.0, 0.0, 1.0);
        Self {
            uu,
            uv,
            u1,
            vu,
            vv,
            v1,
        }
    }

    /// `self` then `n`.
    fn then(&self, n: &ModeMap) -> ModeMap {
        ModeMap {
            uu: n.uu * self.uu + n.uv * self.vu,
            uv: n.uu * self.uv + n.uv * self.vv,
            u1: n.uu * self.u1 + n.uv * self.v1 + n.u1,
            vu: n.vu * self.uu + n.vv * self.vu,
            vv: n.vu * self.uv + n.vv * self.vv,
            v1: n.vu * self.u1 + n.vv * self.v1 + n.v1,
        }
    }
}

/// One map per mode, by component (the pass vectorises).
#[derive(Debug, Clone)]
struct Maps {
    c: [Vec<f64>; 6],
    /// Every `u1`, `v1` is 0 (no constant load): the pass reads four components, not six.
    unloaded: bool,
}

impl Maps {
    fn new(maps: &[ModeMap]) -> Self {
        let g = |f: fn(&ModeMap) -> f64| maps.iter().map(f).collect::<Vec<f64>>();
        Maps {
            c: [
                g(|m| m.uu),
                g(|m| m.uv),
                g(|m| m.u1),
                g(|m| m.vu),
                g(|m| m.vv),
                g(|m| m.v1),
            ],
            unloaded: maps.iter().all(|m| m.u1 == 0.0 && m.v1 == 0.0),
        }
    }

    /// Applies the maps to `(u, v)` (over the common length; built for AVX2 too, chosen at
    /// run time: the same operations in the same order, so the same bits).
    fn apply(&self, u: &mut [f64], v: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present (checked at run time); the function touches only slices.
            unsafe { self.apply_avx2(u, v) };
            return;
        }
        self.apply_body(u, v);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_avx2(&self, u: &mut [f64], v: &mut [f64]) {
        self.apply_body(u, v);
    }

    #[inline(always)]
    fn apply_body(&self, u: &mut [f64], v: &mut [f64]) {
        let [a, b, c, d, e, f] = &self.c;
        if self.unloaded {
            // the loaded pass adds 0 to each product sum: the same values
            let it = u.iter_mut().zip(v.iter_mut()).zip(a).zip(b).zip(d).zip(e);
            for (((((u, v), a), b), d), e) in it {
                let (x, y) = (*u, *v);
                *u = a * x + b * y;
                *v = d * x + e * y;
            }
            return;
        }
        let it = u
            .iter_mut()
            .zip(v.iter_mut())
            .zip(a)
            .zip(b)
            .zip(c)
            .zip(d)
            .zip(e)
            .zip(f);
        for (((((((u, v), a), b), c), d), e), f) in it {
            let (x, y) = (*u, *v);
            *u = a * x + b * y + c;
            *v = d * x + e * y + f;
        }
    }
}

/// How a mode's force-free motion is bounded (module doc).
#[derive(Debug, Clone, Copy)]
enum Kind {
    /// Complex eigenvalues `lr +- i li`; `curv = |ln lambda|²`.
    Osc { lr: f64, li: f64, curv: f64 },
    /// `k = 0`, `c = 0`: exactly quadratic in time.
    Rigid,
    /// Distinct real eigenvalues inside the unit circle.
    Real { l1: f64, l2: f64 },
    /// No bound.
    Unbounded,
}

fn kind_of(mp: &ModeMap, k: f64, c: f64) -> Kind {
    if k == 0.0 {
        return if c == 0.0 {
            Kind::Rigid
        } else {
            Kind::Unbounded
        };
    }
    let tr = mp.uu + mp.vv;
    let det = mp.uu * mp.vv - mp.uv * mp.vu;
    let disc = 0.25 * tr * tr - det;
    if disc < 0.0 {
        let (lr, li) = (0.5 * tr, (-disc).sqrt());
        let rho = det.sqrt();
        if rho > 1.0 + 1e-9 {
            return Kind::Unbounded;
        }
        let theta = li.atan2(lr);
        Kind::Osc {
            lr,
            li,
            curv: rho.ln().powi(2) + theta * theta,
        }
    } else {
        let s = disc.sqrt();
        let (l1, l2) = (0.5 * tr + s, 0.5 * tr - s);
        if l1.abs() > 1.0 + 1e-9 || l2.abs() > 1.0 + 1e-9 || s == 0.0 {
            Kind::Unbounded
        } else {
            Kind::Real { l1, l2 }
        }
    }
}

/// `|C|` of a mode from `x0 = u - u_eq` and `v` (infinite without a bound; 0 for `Rigid`).
fn amplitude(kind: Kind, mp: &ModeMap, x0: f64, v: f64) -> f64 {
    let x1 = mp.uu * x0 + mp.uv * v;
    match kind {
        Kind::Osc { lr, li, .. } => x0.hypot((x0 * lr - x1) / li),
        Kind::Real { l1, l2 } => {
            let bb = (x1 - l1 * x0) / (l2 - l1);
            (x0 - bb).abs() + bb.abs()
        }
        Kind::Rigid => 0.0,
        Kind::Unbounded => f64::INFINITY,
    }
}

/// `(a, b)` of `Im C = a x0 + b v` for an oscillating mode with eigenvalues `lr +- i li`
/// (module doc: `Im C = (x0 Re lambda - x1) / Im lambda`, `x1 = uu x0 + uv v`).
fn im_c_form(lr: f64, li: f64, mp: &ModeMap) -> (f64, f64) {
    ((lr - mp.uu) / li, -mp.uv / li)
}

/// The cubic Hermite interpolant `((a t + b) t + d0) t + y0` of values `y0`, `y1` and
/// derivatives (per unit `t`) `d0`, `d1`: its `(a, b)`.
fn hermite_ab(y0: f64, d0: f64, y1: f64, d1: f64) -> (f64, f64) {
    (
        2.0 * y0 + d0 - 2.0 * y1 + d1,
        -3.0 * y0 - 2.0 * d0 + 3.0 * y1 - d1,
    )
}

/// Range `(max, min)` over `t in [0, 1]` of the cubic Hermite interpolant of values `y0`, `y1`
/// and derivatives (per unit `t`) `d0`, `d1`.
fn hermite_range(y0: f64, d0: f64, y1: f64, d1: f64) -> (f64, f64) {
    let (a, b) = hermite_ab(y0, d0, y1, d1);
    let c = d0;
    let eval = |t: f64| ((a * t + b) * t + c) * t + y0;
    let (mut hi, mut lo) = (y0.max(y1), y0.min(y1));
    let mut take = |t: f64| {
        if t > 0.0 && t < 1.0 {
            let x = eval(t);
            hi = hi.max(x);
            lo = lo.min(x);
        }
    };
    // Roots of 3 a t² + 2 b t + c.
    let (qa, qb, qc) = (3.0 * a, 2.0 * b, c);
    if qa.abs() > 1e-12 * (qb.abs() + qc.abs()) {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let q = -0.5 * (qb + qb.signum() * disc.sqrt());
            take(q / qa);
            if q != 0.0 {
                take(qc / q);
            }
        }
    } else if qb != 0.0 {
        take(-qc / qb);
    }
    (hi, lo)
}

/// The per-mode terms of [`Refiner::open_stretch`] as vectorised passes, for a basis whose
/// modes all oscillate except rigid-body modes of the low part (amplitude 0): `|C| =
/// sqrt(x0² + (ia x0 + ib v)²)` with `Im C = ia x0 + ib v`, `ia = (Re lambda - uu) / Im lambda`,
/// `ib = -uv / Im lambda` (as [`amplitude`]; where the squares could under- or overflow,
/// `hypot`), the low part's `|C| |ln lambda|^4 / 384` and the high part's `|C| min(2, M²
/// |ln lambda|² / 8)`.
#[derive(Debug, Clone)]
struct StretchForm {
    nl: usize,
    ia: Vec<f64>,
    ib: Vec<f64>,
    /// Low rigid-body modes.
    rigid: Vec<usize>,
    /// `|ln lambda|^4 / 384` (low modes) and `min(2, M² |ln lambda|² / 8)` (high modes).
    ce: Vec<f64>,
    cd: Vec<f64>,
}

impl StretchForm {
    fn new(maps: &[ModeMap], kind: &[Kind], nl: usize, max_jump: u64) -> Option<Self> {
        let mm = max_jump as f64;
        let nm = maps.len();
        let mut f = StretchForm {
            nl,
            ia: vec![0.0; nm],
            ib: vec![0.0; nm],
            rigid: Vec::new(),
            ce: vec![0.0; nl],
            cd: vec![0.0; nm - nl],
        };
        for j in 0..nm {
            match kind[j] {
                Kind::Osc { lr, li, curv } => {
                    (f.ia[j], f.ib[j]) = im_c_form(lr, li, &maps[j]);
                    if j < nl {
                        f.ce[j] = curv * curv / 384.0;
                    } else {
                        f.cd[j - nl] = (2.0f64).min(mm * mm * curv / 8.0);
                    }
                }
                Kind::Rigid if j < nl => f.rigid.push(j),
                _ => return None,
            }
        }
        Some(f)
    }

    /// The terms `[te, ta, td, ts]` of [`Refiner::open_stretch`] at state `(u, v)`.
    fn terms(&self, u: &[f64], v: &[f64], ueq: &[f64], t: [&mut Vec<f64>; 4]) {
        let [te, ta, td, ts] = t;
        let nl = self.nl;
        for j in 0..u.len() {
            let x0 = u[j] - ueq[j];
            let y = self.ia[j] * x0 + self.ib[j] * v[j];
            ta[j] = (x0 * x0 + y * y).sqrt();
        }
        for j in 0..u.len() {
            // (squares under 1e-300 or over 1e300 lose the amplitude; a NaN stays NaN)
            if !(ta[j] >= 1e-150 && ta[j] <= 1e150) {
                let x0 = u[j] - ueq[j];
                ta[j] = x0.hypot(self.ia[j] * x0 + self.ib[j] * v[j]);
            }
        }
        for &j in &self.rigid {
            ta[j] = 0.0;
        }
        for j in 0..u.len() {
            ts[j] = ta[j] + ueq[j].abs() + u[j].abs();
        }
        for j in 0..nl {
            te[j] = ta[j] * self.ce[j];
            td[j] = 0.0;
            ta[j] = 0.0;
        }
        for j in nl..u.len() {
            te[j] = 0.0;
            td[j] = ta[j] * self.cd[j - nl];
        }
    }
}

/// The modal data the refinement needs.
#[derive(Debug, Clone)]
pub(crate) struct ModalParts {
    /// Stress row of each probe (length = modes).
    pub stress_rows: Vec<Vec<f64>>,
    /// Modal stiffness `k_j = omega_j²`, damping `c_j`, constant load `f_j`.
    pub k: Vec<f64>,
    pub c: Vec<f64>,
    pub f: Vec<f64>,
    pub beta: f64,
    pub gamma: f64,
    /// Longest jump, steps.
    pub max_jump: u64,
}

/// One probe's data at the two ends of a listed interval: stresses `sa`, `sb`, their low
/// parts `ya`, `yb` and derivatives per step `da`, `db`, `sum_B g_B |S_B|` there (`ea`, `eb`,
/// infinite when not taken), and the slots of the phasors `S_B` taken there (`pa`, `pb`;
/// [`NO_SLOT`] when none).
#[derive(Debug, Clone, Copy)]
struct Ends {
    sa: f64,
    sb: f64,
    ya: f64,
    yb: f64,
    da: f64,
    db: f64,
    ea: f64,
    eb: f64,
    pa: u32,
    pb: u32,
    /// The probe's `E_L / m^4`, `sum_H |r| |C|`, `D_H` and `bd` decayed to the interval's
    /// start ([`Refiner::decay_to`]).
    el: f64,
    ah: f64,
    dh: f64,
    bd: f64,
}

/// No phasor slot.
const NO_SLOT: u32 = u32::MAX;

impl Default for Ends {
    fn default() -> Self {
        Ends {
            sa: 0.0,
            sb: 0.0,
            ya: 0.0,
            yb: 0.0,
            da: 0.0,
            db: 0.0,
            ea: f64::INFINITY,
            eb: f64::INFINITY,
            pa: NO_SLOT,
            pb: NO_SLOT,
            el: f64::INFINITY,
            ah: f64::INFINITY,
            dh: f64::INFINITY,
            bd: f64::INFINITY,
        }
    }
}

/// The block data of the high part (module doc), built once.
struct HighBlocks {
    blk: Vec<usize>,
    /// The centre mode's eigenvalue `lambda_c` of each block (re, im).
    lam: Vec<(f64, f64)>,
    /// Per high mode `j` (from `nl` on): `|mu_j| = |ln lambda_j - ln lambda_c|` of its block.
    mu: Vec<f64>,
    bgrow: Vec<f64>,
    r32: Vec<Vec<f32>>,
    ra: Vec<Vec<f32>>,
    rb: Vec<Vec<f32>>,
    kap: Vec<Vec<f64>>,
    bre: Vec<Vec<f64>>,
    bim: Vec<Vec<f64>>,
}

impl HighBlocks {
    /// Blocks of `BLOCK` consecutive modes from `nl` on; none unless every high mode
    /// oscillates.
    fn new(
        maps: &[ModeMap],
        kind: &[Kind],
        ueq: &[f64],
        rows: &[Vec<f64>],
        nl: usize,
        max_jump: u64,
    ) -> Self {
        let nm = maps.len();
        let osc = kind[nl..].iter().all(|k| matches!(k, Kind::Osc { .. }));
        let mut hb = HighBlocks {
            blk: Vec::new(),
            lam: Vec::new(),
            mu: Vec::new(),
            bgrow: Vec::new(),
            r32: Vec::new(),
            ra: Vec::new(),
            rb: Vec::new(),
            kap: Vec::new(),
            bre: Vec::new(),
            bim: Vec::new(),
        };
        if !osc || nl == nm {
            return hb;
        }
        // ln lambda, Im C = a x + b v.
        let mut lnl = Vec::with_capacity(nm - nl);
        let mut ab = Vec::with_capacity(nm - nl);
        let mut lam = Vec::with_capacity(nm - nl);
        for j in nl..nm {
            if let Kind::Osc { lr, li, .. } = kind[j] {
                let mp = &maps[j];
                let rho = (mp.uu * mp.vv - mp.uv * mp.vu).sqrt();
                lnl.push((rho.ln(), li.atan2(lr), rho));
                ab.push(im_c_form(lr, li, mp));
                lam.push((lr, li));
            }
        }
        let mut b0 = nl;
        while b0 < nm {
            let b1 = (b0 + BLOCK).min(nm);
            let c = lnl[(b0 + b1) / 2 - nl];
            hb.lam.push(lam[(b0 + b1) / 2 - nl]);
            let mut rho_min: f64 = 1.0;
            for &(lr, th, rho) in &lnl[b0 - nl..b1 - nl] {
                hb.mu.push((lr - c.0).hypot(th - c.1) * (1.0 + 1e-12));
                rho_min = rho_min.min(rho);
            }
            hb.blk.push(b0);
            hb.bgrow
                .push(rho_min.powf(-(max_jump as f64)) * (1.0 + 1e-12));
            b0 = b1;
        }
        hb.blk.push(nm);
        for r in rows {
            let ra: Vec<f64> = (nl..nm).map(|j| r[j] * ab[j - nl].0).collect();
            let rb: Vec<f64> = (nl..nm).map(|j| r[j] * ab[j - nl].1).collect();
            // The kernel reads the rows in single precision: per mode, what the rounding can
            // change in |Re S| + |Im S| per unit |C| (|x| <= |C|, |v| <= |C| (1 + |a|) / |b|).
            let r32: Vec<f32> = r[nl..].iter().map(|&x| x as f32).collect();
            let ra32: Vec<f32> = ra.iter().map(|&x| x as f32).collect();
            let rb32: Vec<f32> = rb.iter().map(|&x| x as f32).collect();
            let mut kap: Vec<f64> = (0..nm - nl)
                .map(|i| {
                    let d = |x: f64, y: f32| (x - f64::from(y)).abs();
                    let (a, b) = ab[i];
                    let k = d(r[nl + i], r32[i])
                        + d(ra[i], ra32[i])
                        + d(rb[i], rb32[i]) * (1.0 + a.abs()) / b.abs();
                    if k.is_finite() {
                        k * (1.0 + 1e-12)
                    } else {
                        f64::INFINITY
                    }
                })
                .collect();
            for b in 0..hb.blk.len() - 1 {
                for j in hb.blk[b]..hb.blk[b + 1] {
                    kap[j - nl] *= hb.bgrow[b];
                }
            }
            let nb = hb.blk.len() - 1;
            let bre = (0..nb)
                .map(|b| {
                    (hb.blk[b]..hb.blk[b + 1])
                        .map(|j| f64::from(r32[j - nl]) * ueq[j])
                        .sum()
                })
                .collect();
            let bim = (0..nb)
                .map(|b| {
                    (hb.blk[b]..hb.blk[b + 1])
                        .map(|j| f64::from(ra32[j - nl]) * ueq[j])
                        .sum()
                })
                .collect();
            hb.r32.push(r32);
            hb.ra.push(ra32);
            hb.rb.push(rb32);
            hb.kap.push(kap);
            hb.bre.push(bre);
            hb.bim.push(bim);
        }
        hb
    }
}

/// Powers `G^(2^l)` kept, `l < LEVELS` (longer offsets apply the top one repeatedly).
const LEVELS: usize = 21;
/// The amplitudes' decay is taken anew at a jump's start this many sample strides after the
/// last time (module doc).
const DECAY_EVERY: u64 = 8;
/// Groups of modes of the decay, in the low part and in the high part.
const DECAY_GROUPS: (usize, usize) = (4, 12);

/// Contiguous groups of modes for the decay of the amplitudes (at most
/// [`DECAY_GROUPS`] in the low part `0..nl` and in the high part), as boundaries, with the
/// largest `ln |lambda|` of each group (<= 0; 0 for a mode without decay).
fn decay_groups(maps: &[ModeMap], kind: &[Kind], nl: usize) -> (Vec<usize>, Vec<f64>) {
    let nm = maps.len();
    let ln_rho = |j: usize| -> f64 {
        let mp = &maps[j];
        let rho = match kind[j] {
            Kind::Osc { lr, li, .. } => (mp.uu * mp.vv - mp.uv * mp.vu).sqrt().max(lr.hypot(li)),
            Kind::Real { l1, l2 } => l1.abs().max(l2.abs()),
            Kind::Rigid | Kind::Unbounded => 1.0,
        };
        // (rounded towards no decay)
        let l = rho.ln();
        if l.is_nan() {
            0.0
        } else {
            (l * (1.0 - 1e-9)).min(0.0)
        }
    };
    let mut grp = vec![0];
    let mut lnr = Vec::new();
    for (j0, j1, n) in [(0, nl, DECAY_GROUPS.0), (nl, nm, DECAY_GROUPS.1)] {
        if j1 <= j0 {
            continue;
        }
        let size = (j1 - j0).div_ceil(n);
        let mut a = j0;
        while a < j1 {
            let b = (a + size).min(j1);
            lnr.push((a..b).map(ln_rho).fold(f64::NEG_INFINITY, f64::max));
            grp.push(b);
            a = b;
        }
    }
    (grp, lnr)
}

/// Intervals listed per period before an early flush.
const CANDS: usize = 4096;
/// Phasor slots kept between flushes, and their largest size in bytes (measured: the main
/// job takes 42 a period at the median and all 1024 in its first period, the 60 m string 285
/// and 684; 1 MiB, 372 slots on the main job, costs it 46 more refined steps in the first
/// period, against 4 MiB touched page by page in every run, BENCHMARKS.md "Turn 2, fifteenth
/// session"). Once they are taken, an interval's end takes no block sums until the next
/// flush: the stretch's last block sums, grown, bound it (on the main job 13 more refined
/// steps in its first period, whose block sums then cost 59 % less; BENCHMARKS.md "Turn 2,
/// eighteenth session").
const PH_SLOTS: usize = 1024;
const PH_BYTES: usize = 1 << 20;

/// The exact evaluation of single steps of the open stretch ([`Phasors`]).
#[derive(Debug, Clone)]
struct StepPhasors {
    /// The power tables of the modes that are phasors (oscillating; `(vv - uu) / (2 li)`
    /// and `-uv / li` of their `Im C` in `ca`, `cb`), the modes that are not (`other`: by
    /// their maps' powers), and per probe `sum r_j u_eq,j` over the phasors.
    tab: Phasors,
    ca: Vec<f64>,
    cb: Vec<f64>,
    other: Vec<usize>,
    eq: Vec<f64>,
    /// `C` at the open stretch's start (valid when `c_ok`), and `D = C lambda^(a - s)` at
    /// the anchor `a`.
    c_ok: bool,
    cre: Vec<f64>,
    cim: Vec<f64>,
    anchor: Option<u64>,
    dre: Vec<f64>,
    dim: Vec<f64>,
}

impl StepPhasors {
    /// The phasors are the oscillating modes whose eigenvalue is well defined without
    /// cancellation ([`eigenvalue`]).
    fn new(maps: &[ModeMap], kind: &[Kind], ueq: &[f64], rows: &[Vec<f64>]) -> Self {
        let nm = maps.len();
        let lam: Vec<Option<(f64, f64)>> = (0..nm)
            .map(|j| match kind[j] {
                Kind::Osc { .. } => {
                    let mp = &maps[j];
                    eigenvalue(mp.uu, mp.uv, mp.vu, mp.vv)
                }
                _ => None,
            })
            .collect();
        let (ca, cb): (Vec<f64>, Vec<f64>) = (0..nm)
            .map(|j| match lam[j] {
                Some((_, li)) => (0.5 * (maps[j].vv - maps[j].uu) / li, -maps[j].uv / li),
                None => (0.0, 0.0),
            })
            .unzip();
        let eq = rows
            .iter()
            .map(|r| {
                (0..nm)
                    .filter(|&j| lam[j].is_some())
                    .map(|j| r[j] * ueq[j])
                    .sum()
            })
            .collect();
        StepPhasors {
            tab: Phasors::new(&lam, LEVELS),
            ca,
            cb,
            other: (0..nm).filter(|&j| lam[j].is_none()).collect(),
            eq,
            c_ok: false,
            cre: vec![0.0; nm],
            cim: vec![0.0; nm],
            anchor: None,
            dre: vec![0.0; nm],
            dim: vec![0.0; nm],
        }
    }
}

/// The amplitudes' decay over a stretch (module doc): contiguous groups of modes
/// `grp[g]..grp[g + 1]` (the low and the high modes apart), `lnr[g]` the largest `ln
/// |lambda|` of a group (its slowest decay, <= 0), and per probe, term and group the sums of
/// `|r_j| t_j` at the stretch start (`gsum[(4 p + t) ng + g]`, terms `E_L`, `A`, `D_H`,
/// `bd`). [`Refiner`]'s `el`, `ah`, `dh`, `bd` hold these decayed to `step`, the start of a
/// jump (valid for every later step; each listed interval keeps those of its start in its
/// [`Ends`], since it is refined after later decays); `el0`, `ah0`, `dh0`, `bd0` are their
/// values at the stretch start (a decayed value never exceeds them; `el0` is infinite when
/// the probe has no bound). `fac`: scratch of the group factors.
#[derive(Debug, Clone)]
struct Decay {
    grp: Vec<usize>,
    lnr: Vec<f64>,
    gsum: Vec<f64>,
    fac: Vec<f64>,
    el0: Vec<f64>,
    ah0: Vec<f64>,
    dh0: Vec<f64>,
    bd0: Vec<f64>,
    step: u64,
}

impl Decay {
    fn new(maps: &[ModeMap], kind: &[Kind], nl: usize, probes: usize) -> Self {
        let (grp, lnr) = decay_groups(maps, kind, nl);
        let ng = lnr.len();
        Decay {
            gsum: vec![0.0; 4 * probes * ng],
            fac: vec![0.0; ng],
            grp,
            lnr,
            el0: vec![0.0; probes],
            ah0: vec![0.0; probes],
            dh0: vec![0.0; probes],
            bd0: vec![0.0; probes],
            step: 0,
        }
    }
}

/// Refinement machinery of the modal engine.
#[derive(Debug, Clone)]
struct Refiner {
    rows: Vec<Vec<f64>>,
    /// One-step maps.
    maps: Vec<ModeMap>,
    /// `levels[l]`: the maps over `2^l` steps of the modes `0..nlv`, `nlv` past the low part
    /// and every mode that is no phasor (the modes the refinement steps or takes by their
    /// maps' powers); `full`: the same over every mode, built when first needed (the
    /// verification's stepped refinement, [`verify_extrema_bounds`]). Tables over every mode
    /// would be most of the tracker's memory.
    levels: Vec<Maps>,
    full: Option<Vec<Maps>>,
    kind: Vec<Kind>,
    ueq: Vec<f64>,
    max_jump: u64,
    /// Modes `0..nl` form the low part.
    nl: usize,
    /// Over the low modes: the per-mode derivative form `g' = du x + dv v` ([`LowForms`],
    /// taken with the stress rows `rows`); per probe `sum r_j du_j u_eq,j`.
    low: LowForms,
    cdl: Vec<f64>,
    /// Scratch of [`LowForms::eval`].
    low_out: Vec<(f64, f64)>,
    /// Per probe: `sum_H r_j u_eq,j`.
    ch: Vec<f64>,
    /// Blocks of high modes (module doc): `blk[b]..blk[b + 1]`, empty without blocks;
    /// `mu[j - nl] = |ln lambda_j - ln lambda_c|` of mode `j`'s block, `bgrow[b] = rho_min^-M`.
    blk: Vec<usize>,
    mu: Vec<f64>,
    bgrow: Vec<f64>,
    /// Per probe over the high modes, in single precision for [`block_sum`]: the stress row
    /// and `Im C_j = a_j x_j + b_j v_j` times `r_j`; `kap`: what their rounding changes in
    /// `|Re S| + |Im S|` per unit `|C_j|`, times `g_B` (infinite where the rows do not fit),
    /// and `e32` (per probe, for the current stretch) its bound `sum_B g_B sum_{j in B} kap_j
    /// |C_j|` on the block sums and their phasors.
    r32: Vec<Vec<f32>>,
    ra: Vec<Vec<f32>>,
    rb: Vec<Vec<f32>>,
    kap: Vec<Vec<f64>>,
    e32: Vec<f64>,
    /// Per probe and block: the `u_eq` parts of `Re S_B`, `Im S_B`.
    bre: Vec<Vec<f64>>,
    bim: Vec<Vec<f64>>,
    /// Blocks, and the powers `lambda_c^q` (`pw_fwd`) and `lambda_c^-q` (`pw_back`) of their
    /// centre eigenvalues for `q = 0..=max_jump`: `Re` at `[q 2 nb + B]`, `Im` at
    /// `[q 2 nb + nb + B]`.
    nb: usize,
    pw_fwd: Vec<f64>,
    pw_back: Vec<f64>,
    /// Phasors `S_B` of block sums taken since the last flush, `2 nb` per slot (`Re`, then
    /// `Im`), `ph_cap` slots; `ph_used` taken. Without a free slot a block sum keeps no phasor.
    ph: Vec<f64>,
    ph_cap: usize,
    ph_used: usize,
    /// Per probe: the phasor slot of the block sums in `la`, `lb`.
    la_ph: Vec<u32>,
    lb_ph: Vec<u32>,
    /// Per probe and interior step `q` of the interval being refined: the high part's bounds
    /// (`p max_jump + q`), from [`Refiner::high_bounds`].
    hq_hi: Vec<f64>,
    hq_lo: Vec<f64>,
    /// Per probe, for the current stretch: `sum_B g_B W_B / 2`, `W_B = sum_B |r_j| |C_j|
    /// |mu_j|`.
    bd: Vec<f64>,
    /// Per probe: the last step of the stretch where the block sums were taken, and their
    /// `sum_B g_B |S_B|` there (it bounds them later: `|S_B(s + q)| <= |S_B(s)| + q W_B`).
    bl_step: Vec<Option<u64>>,
    bl_val: Vec<f64>,
    /// `bd` when they were taken (valid from that step on).
    bl_bd: Vec<f64>,
    /// Per probe: the previous period's extrema pulled 10 % into their range, a hint of
    /// where this period's will be (it only decides where block sums are worth taking).
    hint_max: Vec<f64>,
    hint_min: Vec<f64>,
    /// Per probe: `|r_j|`.
    rabs: Vec<Vec<f64>>,
    /// Per mode, scratch of [`Refiner::open_stretch`]: the terms of `E_L`, `A`, `D_H`, the
    /// margin and `bd`; `form` computes the first four in vectorised passes where every mode
    /// oscillates (or is a low rigid-body mode).
    terms: [Vec<f64>; 5],
    form: Option<StretchForm>,
    /// Per probe, for the current stretch: `E_L / m^4`, `sum_H |r| |C|`, `D_H`, margin.
    el: Vec<f64>,
    ah: Vec<f64>,
    dh: Vec<f64>,
    margin: Vec<f64>,
    /// The amplitudes' decay over the stretch: `el`, `ah`, `dh`, `bd` hold the sums decayed
    /// to `dec.step`.
    dec: Decay,
    /// Whether a stretch is open (its bounds and start state valid).
    open: bool,
    st_step: u64,
    st_u: Vec<f64>,
    st_v: Vec<f64>,
    /// Step of the work state `(wu, wv)` in the open stretch, if valid.
    w_step: Option<u64>,
    /// Low part (value, derivative per step) per probe at the start of the current jump, and
    /// at `cache_step`.
    la: Vec<(f64, f64, f64)>,
    lb: Vec<(f64, f64, f64)>,
    cache_step: Option<u64>,
    jump_step: u64,
    /// Listed intervals: start step, length, bounds (`CANDS x probes`).
    c_step: Vec<u64>,
    c_m: Vec<u64>,
    c_hi: Vec<f64>,
    c_lo: Vec<f64>,
    /// Per listed interval and probe, for the per-step bounds of the refinement: the probe
    /// stresses at both ends, their low parts and the block sums there (`CANDS x probes`).
    c_ends: Vec<Ends>,
    order: Vec<(f64, usize)>,
    used: usize,
    wu: Vec<f64>,
    wv: Vec<f64>,
    /// The low modes' work state (`lu`, `lv`, `nl` long) at `l_step`, if valid.
    lu: Vec<f64>,
    lv: Vec<f64>,
    l_step: Option<u64>,
    mask: Vec<bool>,
    /// The candidate steps of the interval being refined (offsets from its start, `max_jump`
    /// long), and per candidate step the probes that are candidates there (`max_jump x
    /// probes`).
    csteps: Vec<u64>,
    cmask: Vec<bool>,
    /// Values of a crossing interval, `max_jump x probes`.
    vals: Vec<f64>,
    /// The low part at each candidate step of the interval being refined, per probe
    /// (`max_jump x probes`).
    cyl: Vec<f64>,
    /// The exact evaluation of single steps.
    sp: StepPhasors,
    verify: bool,
    checks: u64,
    violations: u64,
}

impl Refiner {
    fn new(m: ModalParts, probes: usize, dt: f64) -> Self {
        let nm = m.k.len();
        let maps: Vec<ModeMap> = (0..nm)
            .map(|j| ModeMap::newmark(m.k[j], m.c[j], m.f[j], m.beta, m.gamma, dt))
            .collect();
        let kind: Vec<Kind> = (0..nm).map(|j| kind_of(&maps[j], m.k[j], m.c[j])).collect();
        let ueq: Vec<f64> = (0..nm)
            .map(|j| if m.k[j] == 0.0 { 0.0 } else { m.f[j] / m.k[j] })
            .collect();
        let max_jump = m.max_jump.max(1);
        let mm = max_jump as f64;
        // The low part: the leading modes with M |ln lambda| < 4.4 (Hermite remainder below
        // the amplitude) or exactly quadratic.
        let nl = kind
            .iter()
            .position(|k| match *k {
                Kind::Osc { curv, .. } => mm * mm * curv >= 4.4 * 4.4,
                Kind::Rigid => false,
                _ => true,
            })
            .unwrap_or(nm);
        // g'(0) = du x0 + dv v0 per step (module doc).
        let (du, dv): (Vec<f64>, Vec<f64>) = (0..nl)
            .map(|j| match kind[j] {
                Kind::Osc { lr, li, .. } => {
                    let mp = &maps[j];
                    let rho = (mp.uu * mp.vv - mp.uv * mp.vu).sqrt();
                    let theta = li.atan2(lr);
                    (rho.ln() - theta * (lr - mp.uu) / li, theta * mp.uv / li)
                }
                _ => (0.0, dt),
            })
            .unzip();
        let rows = m.stress_rows;
        let cdl = rows
            .iter()
            .map(|r| (0..nl).map(|j| r[j] * du[j] * ueq[j]).sum())
            .collect();
        let ch = rows
            .iter()
            .map(|r| r[nl..].iter().zip(&ueq[nl..]).map(|(a, b)| a * b).sum())
            .collect();
        let hb = HighBlocks::new(&maps, &kind, &ueq, &rows, nl, max_jump);
        let nb = hb.lam.len();
        let powers = |inv: bool| {
            let mut t = vec![0.0; (max_jump as usize + 1) * 2 * nb];
            for (b, &(lr, li)) in hb.lam.iter().enumerate() {
                // lambda^-1 = conj(lambda) / |lambda|^2
                let n2 = lr * lr + li * li;
                let (sr, si) = if inv { (lr / n2, -li / n2) } else { (lr, li) };
                let (mut zr, mut zi) = (1.0, 0.0);
                for q in 0..=max_jump as usize {
                    t[q * 2 * nb + b] = zr;
                    t[q * 2 * nb + nb + b] = zi;
                    (zr, zi) = (zr * sr - zi * si, zr * si + zi * sr);
                }
            }
            t
        };
        let (pw_fwd, pw_back) = (powers(false), powers(true));
        // Phasor slots: up to PH_SLOTS, and at most PH_BYTES of them.
        let ph_cap = if nb == 0 {
            0
        } else {
            PH_SLOTS.min(PH_BYTES / (16 * nb)).max(1)
        };
        let low = LowForms::new(&du, &dv, nl);
        let rabs = rows
            .iter()
            .map(|r| r.iter().map(|x| x.abs()).collect())
            .collect();
        let form = StretchForm::new(&maps, &kind, nl, max_jump);
        let sp = StepPhasors::new(&maps, &kind, &ueq, &rows);
        let nlv = sp.other.iter().map(|&j| j + 1).fold(nl, usize::max);
        let levels = level_maps(&maps[..nlv]);
        Refiner {
            dec: Decay::new(&maps, &kind, nl, probes),
            sp,
            bl_bd: vec![0.0; probes],
            rows,
            maps,
            levels,
            full: None,
            kind,
            ueq,
            max_jump,
            nl,
            low,
            cdl,
            low_out: vec![(0.0, 0.0); probes],
            ch,
            blk: hb.blk,
            mu: hb.mu,
            bgrow: hb.bgrow,
            r32: hb.r32,
            ra: hb.ra,
            rb: hb.rb,
            kap: hb.kap,
            e32: vec![0.0; probes],
            bre: hb.bre,
            bim: hb.bim,
            nb,
            pw_fwd,
            pw_back,
            ph: vec![0.0; ph_cap * 2 * nb],
            ph_cap,
            ph_used: 0,
            la_ph: vec![NO_SLOT; probes],
            lb_ph: vec![NO_SLOT; probes],
            hq_hi: vec![0.0; max_jump as usize * probes],
            hq_lo: vec![0.0; max_jump as usize * probes],
            rabs,
            terms: std::array::from_fn(|_| vec![0.0; nm]),
            form,
            bd: vec![0.0; probes],
            bl_step: vec![None; probes],
            bl_val: vec![0.0; probes],
            hint_max: vec![f64::NEG_INFINITY; probes],
            hint_min: vec![f64::INFINITY; probes],
            el: vec![0.0; probes],
            ah: vec![0.0; probes],
            dh: vec![0.0; probes],
            margin: vec![0.0; probes],
            open: false,
            st_step: 0,
            st_u: vec![0.0; nm],
            st_v: vec![0.0; nm],
            w_step: None,
            la: vec![(0.0, 0.0, f64::INFINITY); probes],
            lb: vec![(0.0, 0.0, f64::INFINITY); probes],
            cache_step: None,
            jump_step: 0,
            c_step: vec![0; CANDS + 1],
            c_m: vec![0; CANDS + 1],
            c_hi: vec![0.0; (CANDS + 1) * probes],
            c_lo: vec![0.0; (CANDS + 1) * probes],
            // (filled as intervals are listed: a period lists a few hundred)
            c_ends: Vec::with_capacity((CANDS + 1) * probes),
            order: Vec::with_capacity(CANDS + 1),
            used: 0,
            wu: vec![0.0; nm],
            wv: vec![0.0; nm],
            lu: vec![0.0; nl],
            lv: vec![0.0; nl],
            l_step: None,
            mask: vec![false; probes],
            csteps: vec![0; max_jump as usize],
            cmask: vec![false; max_jump as usize * probes],
            vals: vec![0.0; max_jump as usize * probes],
            cyl: vec![0.0; max_jump as usize * probes],
            verify: VERIFY.load(Ordering::Relaxed),
            checks: 0,
            violations: 0,
        }
    }

    /// Opens a force-free stretch at `step` with state `(u, v)`: its bounds (module doc).
    fn open_stretch(&mut self, step: u64, u: &[f64], v: &[f64]) {
        let mm = self.max_jump as f64;
        self.st_step = step;
        self.st_u.copy_from_slice(u);
        self.st_v.copy_from_slice(v);
        self.w_step = None;
        self.l_step = None;
        self.sp.c_ok = false;
        self.sp.anchor = None;
        self.bl_step.fill(None);
        let base = self.maps.as_slice();
        // Per mode: the Hermite remainder (low), amplitude and chord terms (high), the scale of
        // the rounding, and the block growth; then per probe, sums against |r|.
        let [te, ta, td, ts, tw] = &mut self.terms;
        if let Some(f) = &self.form {
            f.terms(u, v, &self.ueq, [te, ta, td, ts]);
            tw.fill(0.0);
        } else {
            for j in 0..u.len() {
                let kind = self.kind[j];
                let amp = match kind {
                    // A rigid-body mode grows: only the low part (exact) handles it.
                    Kind::Rigid if j >= self.nl => f64::INFINITY,
                    _ => amplitude(kind, &base[j], u[j] - self.ueq[j], v[j]),
                };
                (te[j], ta[j], td[j]) = match kind {
                    _ if j < self.nl => match kind {
                        Kind::Osc { curv, .. } => (amp * curv * curv / 384.0, 0.0, 0.0),
                        _ => (0.0, 0.0, 0.0),
                    },
                    Kind::Osc { curv, .. } => (0.0, amp, amp * (2.0f64).min(mm * mm * curv / 8.0)),
                    _ => (0.0, amp, 2.0 * amp),
                };
                ts[j] = amp + self.ueq[j].abs() + u[j].abs();
                tw[j] = 0.0;
            }
        }
        // (blocks exist only when every high mode oscillates: its amplitude is finite)
        for b in 0..self.blk.len().saturating_sub(1) {
            for j in self.blk[b]..self.blk[b + 1] {
                tw[j] = 0.5 * self.bgrow[b] * self.mu[j - self.nl] * ta[j];
            }
        }
        let finite = ts.iter().all(|x| x.is_finite());
        let ng = self.dec.lnr.len();
        for p in 0..self.rows.len() {
            let r = &self.rabs[p];
            if finite {
                // per group (the decay's), and their totals
                let mut tot = [0.0; 4];
                for (t, term) in [&te[..], &ta[..], &td[..], &tw[..]].into_iter().enumerate() {
                    for g in 0..ng {
                        let (j0, j1) = (self.dec.grp[g], self.dec.grp[g + 1]);
                        let x = dot4(&r[j0..j1], &term[j0..j1]);
                        self.dec.gsum[(4 * p + t) * ng + g] = x;
                        tot[t] += x;
                    }
                }
                [self.el[p], self.ah[p], self.dh[p], self.bd[p]] = tot;
                self.margin[p] = dot4(r, ts);
                continue;
            }
            self.dec.gsum[4 * p * ng..][..4 * ng].fill(f64::INFINITY);
            // a mode without a bound: only where the probe sees it (0 * inf is not 0)
            let sum = |t: &[f64]| {
                r.iter()
                    .zip(t)
                    .filter(|(r, _)| **r != 0.0)
                    .map(|(r, t)| r * t)
                    .sum::<f64>()
            };
            (self.el[p], self.ah[p], self.dh[p]) = (sum(te), sum(ta), sum(td));
            (self.margin[p], self.bd[p]) = (sum(ts), sum(tw));
        }
        // the rounding of the single-precision block rows (blocks: every amplitude finite)
        if !self.blk.is_empty() {
            for p in 0..self.rows.len() {
                let e = dot4(&self.kap[p], &ta[self.nl..]);
                // (an infinite kap against a zero amplitude: no bound from the blocks)
                self.e32[p] = if e.is_nan() { f64::INFINITY } else { e };
            }
        }
        for p in 0..self.rows.len() {
            // Rounding of the sums and of the recurrence: a relative margin.
            self.margin[p] = self.margin[p] * 1e-9 + 1e-300;
            if !(self.el[p] + self.ah[p] + self.dh[p]).is_finite() {
                self.el[p] = f64::INFINITY;
            }
        }
        // (a probe without a bound: no decay)
        for p in 0..self.rows.len() {
            if !self.el[p].is_finite() {
                self.dec.gsum[4 * p * ng..][..4 * ng].fill(f64::INFINITY);
            }
        }
        self.dec.el0.copy_from_slice(&self.el);
        self.dec.ah0.copy_from_slice(&self.ah);
        self.dec.dh0.copy_from_slice(&self.dh);
        self.dec.bd0.copy_from_slice(&self.bd);
        self.dec.step = step;
        self.open = true;
    }

    /// `el`, `ah`, `dh`, `bd` decayed from the stretch start to `step`: per group of modes
    /// `|C_j(step)| <= |C_j(start)| e^{(step - start) lnr_g}` (`|C_j lambda^n| = |C_j|
    /// rho^n`; for real eigenvalues `|A| l1^n + |B| l2^n <= (|A| + |B|) max |l|^n`), never
    /// above the values at the start.
    fn decay_to(&mut self, step: u64) {
        let d = (step - self.st_step) as f64;
        let ng = self.dec.lnr.len();
        for (f, l) in self.dec.fac.iter_mut().zip(&self.dec.lnr) {
            // (a factor rounded up; never 0, so an infinite sum stays infinite)
            *f = ((d * l).exp() * (1.0 + 1e-12)).clamp(f64::MIN_POSITIVE, 1.0);
        }
        for p in 0..self.rows.len() {
            let g = &self.dec.gsum[4 * p * ng..][..4 * ng];
            let s = |t: usize| dot4(&g[t * ng..][..ng], &self.dec.fac);
            self.el[p] = s(0).min(self.dec.el0[p]);
            self.ah[p] = s(1).min(self.dec.ah0[p]);
            self.dh[p] = s(2).min(self.dec.dh0[p]);
            self.bd[p] = s(3).min(self.dec.bd0[p]);
        }
        self.dec.step = step;
    }

    /// Low part (value, derivative per step) of every probe at state `(u, v)` into `la`
    /// (`lb` when `at_end`), with `sum_B g_B |S_B|` of the probes that take block sums when
    /// `blocks` (else infinite).
    fn low_values(&mut self, u: &[f64], v: &[f64], at_end: bool, blocks: bool) {
        let mut ld = std::mem::take(&mut self.low_out);
        self.low.eval(&self.rows, u, v, &mut ld);
        let mut out = std::mem::take(if at_end { &mut self.lb } else { &mut self.la });
        let mut slots = std::mem::take(if at_end {
            &mut self.lb_ph
        } else {
            &mut self.la_ph
        });
        for (p, o) in out.iter_mut().enumerate() {
            let (y, d) = ld[p];
            let (e, slot) = if blocks && !self.blk.is_empty() {
                self.block_sum(p, u, v)
            } else {
                (f64::INFINITY, NO_SLOT)
            };
            *o = (y, d - self.cdl[p], e);
            slots[p] = slot;
        }
        *(if at_end { &mut self.lb } else { &mut self.la }) = out;
        *(if at_end {
            &mut self.lb_ph
        } else {
            &mut self.la_ph
        }) = slots;
        self.low_out = ld;
    }

    /// `sum_B g_B |S_B|`, `S_B = sum_{j in B} r_j C_j` at state `(u, v)`, of probe `p`
    /// ([`block_sum`]), and the slot its phasors went to ([`NO_SLOT`] when none was free).
    fn block_sum(&mut self, p: usize, u: &[f64], v: &[f64]) -> (f64, u32) {
        let nl = self.nl;
        let rows = BlockRows {
            r: &self.r32[p],
            ra: &self.ra[p],
            rb: &self.rb[p],
            bre: &self.bre[p],
            bim: &self.bim[p],
            grow: &self.bgrow,
        };
        let w = 2 * self.nb;
        if self.ph_used < self.ph_cap {
            let slot = self.ph_used;
            self.ph_used += 1;
            let ph = &mut self.ph[slot * w..(slot + 1) * w];
            let e = block_sum(&rows, &u[nl..], &v[nl..], Some(ph));
            (e + self.e32[p], slot as u32)
        } else {
            (
                block_sum(&rows, &u[nl..], &v[nl..], None) + self.e32[p],
                NO_SLOT,
            )
        }
    }

    /// Forgets the phasors (after a flush: no listed interval refers to them).
    fn clear_phasors(&mut self) {
        self.ph_used = 0;
        self.la_ph.fill(NO_SLOT);
        self.lb_ph.fill(NO_SLOT);
    }

    /// `sum_B Re(P_B S_B)` of the phasors in `slot` and the powers `P` at row `q` of `pw`.
    fn rotated(&self, pw: &[f64], q: usize, slot: u32) -> f64 {
        let (nb, w) = (self.nb, 2 * self.nb);
        let (s, p) = (&self.ph[slot as usize * w..][..w], &pw[q * w..][..w]);
        dot4(&p[..nb], &s[..nb]) - dot4(&p[nb..], &s[nb..])
    }

    /// The high part's bounds of probe `p` at every interior step `q` of listed interval `i`
    /// (`m` steps) into `hq_hi`, `hq_lo` (without the margin): the amplitude, the chord and
    /// the block moduli of [`Refiner::bound`] taken at the step (module doc), and where the
    /// phasors of an end are kept, `Re sum_B lambda_c^q S_B(a) +- q 2 bd` (from the start
    /// `a`) or `Re sum_B lambda_c^-(m - q) S_B(b) +- (m - q) 2 bd` (from the end `b`), from
    /// the nearer end that has them.
    fn high_bounds(&mut self, i: usize, p: usize, m: u64) {
        let e = self.c_ends[i * self.mask.len() + p];
        let mf = m as f64;
        let (ha, hb) = (e.sa - e.ya, e.sb - e.yb);
        // |S_B(a + q)| <= g_B |S_B(a)| + q W_B, and from the other end.
        let grow = 2.0 * e.bd;
        let o = p * self.max_jump as usize;
        for q in 1..m {
            let qf = q as f64;
            let chord = ha + (hb - ha) * (qf / mf);
            let blocks = (e.ea + qf * grow).min(e.eb + (mf - qf) * grow);
            let amp = e.ah.min(blocks);
            let mut hi = (self.ch[p] + amp).min(chord + e.dh);
            let mut lo = (self.ch[p] - amp).max(chord - e.dh);
            let from_a = e.pa != NO_SLOT && (2 * q <= m || e.pb == NO_SLOT);
            let phasor = if from_a {
                Some((self.rotated(&self.pw_fwd, q as usize, e.pa), qf * grow))
            } else if e.pb != NO_SLOT {
                let back = (m - q) as usize;
                Some((self.rotated(&self.pw_back, back, e.pb), back as f64 * grow))
            } else {
                None
            };
            if let Some((t, err)) = phasor {
                // (the phasors of the single-precision rows: within e32 of the exact ones)
                let err = err + self.e32[p];
                hi = hi.min(self.ch[p] + t + err);
                lo = lo.max(self.ch[p] + t - err);
            }
            self.hq_hi[o + q as usize] = hi;
            self.hq_lo[o + q as usize] = lo;
        }
    }

    /// Records block sums `e` (if finite) taken for probe `p` at `step`.
    fn note_blocks(&mut self, p: usize, step: u64, e: f64) {
        if e.is_finite() {
            self.bl_step[p] = Some(step);
            self.bl_val[p] = e;
            self.bl_bd[p] = self.bd[p];
        }
    }

    /// Bound `(hi, lo)` of probe `p` over an interval of `m` steps with probe stresses
    /// `sa`, `sb` at its ends (the low parts in `la`, `lb`). With `within = (max, min)` the
    /// low part's cubic is first bounded by its end values and slopes (`|h10|, |h11| <= 4/27`
    /// on `[0, 1]`), and that bound is returned when it cannot beat `(max, min)` (the exact
    /// range of the cubic could not either).
    fn bound(&self, p: usize, m: u64, sa: f64, sb: f64, within: Option<(f64, f64)>) -> (f64, f64) {
        if !self.el[p].is_finite() {
            return (f64::INFINITY, f64::NEG_INFINITY);
        }
        let mf = m as f64;
        let ((ya, da, _), (yb, db, _)) = (self.la[p], self.lb[p]);
        let rest = self.bound_high(p, m, sa, sb);
        if let Some((max, min)) = within {
            let s = (4.0 / 27.0) * mf * (da.abs() + db.abs());
            let (hi, lo) = (ya.max(yb) + s + rest.0, ya.min(yb) - s + rest.1);
            if hi <= max && lo >= min {
                return (hi, lo);
            }
        }
        let (h_hi, h_lo) = hermite_range(ya, mf * da, yb, mf * db);
        (h_hi + rest.0, h_lo + rest.1)
    }

    /// The terms of [`Refiner::bound`] beyond the low part's cubic: its remainder, the high
    /// part's bound and the margin (`+` for the upper bound, `-` for the lower).
    fn bound_high(&self, p: usize, m: u64, sa: f64, sb: f64) -> (f64, f64) {
        let mf = m as f64;
        let ((ya, _, ea), (yb, _, eb)) = (self.la[p], self.lb[p]);
        let e = self.el[p] * mf.powi(4);
        let (ha, hb) = (sa - ya, sb - yb);
        // |Re sum_H r_j C_j lambda_j^q| <= sum_B g_B min(|S_B(a)| + q W_B,
        // |S_B(b)| + (m - q) W_B): the mean of the two with both ends, else one.
        let blocks = match (ea.is_finite(), eb.is_finite()) {
            (true, true) => 0.5 * (ea + eb) + mf * self.bd[p],
            (true, false) => ea + 2.0 * mf * self.bd[p],
            (false, true) => eb + 2.0 * mf * self.bd[p],
            (false, false) => f64::INFINITY,
        };
        let amp = self.ah[p].min(blocks);
        let hi_h = (self.ch[p] + amp).min(ha.max(hb) + self.dh[p]);
        let lo_h = (self.ch[p] - amp).max(ha.min(hb) - self.dh[p]);
        let w = self.margin[p];
        (e + hi_h + w, -e + lo_h - w)
    }

    /// Bound `(hi, lo)` of probe `p` at the interior step `q` of the interval being refined
    /// whose low part there is `yl` (exact): the high part's bounds of
    /// [`Refiner::high_bounds`] (taken before).
    fn step_bound(&self, p: usize, q: u64, yl: f64) -> (f64, f64) {
        if !self.dec.el0[p].is_finite() {
            return (f64::INFINITY, f64::NEG_INFINITY);
        }
        let k = p * self.max_jump as usize + q as usize;
        let w = self.margin[p];
        (yl + self.hq_hi[k] + w, yl + self.hq_lo[k] - w)
    }

    /// Bound `(hi, lo)` of probe `p` at the interior step `q` of listed interval `i` (`m`
    /// steps) before its low part is stepped: the high part's bounds (taken before) and the
    /// low part's cubic Hermite interpolant at the step, widened by its remainder there,
    /// `16 E_L q² (m - q)² / m^4` (module doc).
    fn pre_bound(&self, i: usize, p: usize, q: u64, m: u64) -> (f64, f64) {
        if !self.dec.el0[p].is_finite() {
            return (f64::INFINITY, f64::NEG_INFINITY);
        }
        let e = self.c_ends[i * self.mask.len() + p];
        let (qf, mf) = (q as f64, m as f64);
        let (y0, d0) = (e.ya, mf * e.da);
        let (a, b) = hermite_ab(y0, d0, e.yb, mf * e.db);
        let t = qf / mf;
        let h = ((a * t + b) * t + d0) * t + y0;
        let r = 16.0 * e.el * (qf * (mf - qf)).powi(2);
        let k = p * self.max_jump as usize + q as usize;
        let w = self.margin[p];
        (h + r + self.hq_hi[k] + w, h - r + self.hq_lo[k] - w)
    }

    /// Whether probe `p` can beat `(max, min)` at an interior step of listed interval `i`
    /// (`m` steps) by [`Refiner::pre_bound`].
    fn may_beat(&self, i: usize, p: usize, m: u64, max: f64, min: f64) -> bool {
        (1..m).any(|q| {
            let (hi, lo) = self.pre_bound(i, p, q, m);
            hi > max || lo < min
        })
    }

    /// Keeps the candidate steps `csteps[..n]` (per probe: `cmask`, the low part `cyl`) where
    /// a probe's per-step bound ([`Refiner::step_bound`]) beats the extrema of `cur`, in
    /// order at the front; returns how many.
    fn filter_candidates(&mut self, n: usize, cur: &ExtremaRecord) -> usize {
        let np = self.mask.len();
        let mut kept = 0;
        for k in 0..n {
            let q = self.csteps[k];
            let mut any = false;
            for p in 0..np {
                let i = k * np + p;
                let c = self.cmask[i] && {
                    let (hi, lo) = self.step_bound(p, q, self.cyl[i]);
                    hi > cur.max_stress_pa[p] || lo < cur.min_stress_pa[p]
                };
                self.cmask[kept * np + p] = c;
                self.cyl[kept * np + p] = self.cyl[i];
                any |= c;
            }
            if any {
                self.csteps[kept] = q;
                kept += 1;
            }
        }
        kept
    }

    /// The low modes' work state at `step` of the open stretch (as [`Refiner::rebuild`]).
    fn rebuild_low(&mut self, step: u64) {
        let nl = self.nl;
        let d = match self.l_step {
            Some(w) if w <= step => step - w,
            _ => {
                self.lu.copy_from_slice(&self.st_u[..nl]);
                self.lv.copy_from_slice(&self.st_v[..nl]);
                step - self.st_step
            }
        };
        self.l_step = Some(step);
        advance(&self.levels, &mut self.lu, &mut self.lv, d);
    }

    /// The work state at `step` of the open stretch, rebuilt from its start (or advanced
    /// from the work state when that is not later).
    fn rebuild(&mut self, step: u64) {
        let d = match self.w_step {
            Some(w) if w <= step => step - w,
            _ => {
                self.wu.copy_from_slice(&self.st_u);
                self.wv.copy_from_slice(&self.st_v);
                step - self.st_step
            }
        };
        self.w_step = Some(step);
        let full = self.full.get_or_insert_with(|| level_maps(&self.maps));
        advance(full, &mut self.wu, &mut self.wv, d);
    }

    /// The phasors `D` at `step` of the open stretch: forward from the anchor when that is
    /// not later and takes no more products, else from `C` at the stretch start.
    fn anchor(&mut self, step: u64) {
        let s = self.st_step;
        debug_assert!(step >= s, "anchor {step} before the stretch start {s}");
        let sp = &mut self.sp;
        if !sp.c_ok {
            for j in 0..sp.cre.len() {
                let x0 = self.st_u[j] - self.ueq[j];
                // zero for a mode that is no phasor (its coefficients are 0; a phasor's
                // -uv / li is not)
                sp.cre[j] = if sp.cb[j] != 0.0 { x0 } else { 0.0 };
                sp.cim[j] = sp.ca[j] * x0 + sp.cb[j] * self.st_v[j];
            }
            sp.c_ok = true;
            sp.anchor = None;
        }
        let from_start = sp.tab.products(step - s);
        match sp.anchor {
            Some(a) if a == step => return,
            Some(a) if a < step && sp.tab.products(step - a) <= from_start => {
                sp.tab.rotate(&mut sp.dre, &mut sp.dim, step - a);
            }
            _ => {
                sp.tab
                    .rotate_from(&mut sp.dre, &mut sp.dim, &sp.cre, &sp.cim, step - s);
            }
        }
        sp.anchor = Some(step);
    }

    /// The anchor for the steps `first..=last` (`last - first` below the consecutive powers'
    /// count) that the fewest products reach: among the steps `a <= first` whose consecutive
    /// powers cover `last` (and not before the stretch start), the one whose offset from the
    /// anchor now (when before it) or from the stretch start has the fewest nonzero digits,
    /// the latest of those.
    fn anchor_for(&self, first: u64, last: u64) -> u64 {
        let sp = &self.sp;
        let s = self.st_step;
        let lo = (last + 1).saturating_sub(sp.tab.near() as u64).max(s);
        let prev = sp.anchor.filter(|_| sp.c_ok);
        let cost = |a: u64| -> u32 {
            let from_start = sp.tab.products(a - s);
            match prev {
                Some(b) if b == a => 0,
                Some(b) if b < a => sp.tab.products(a - b).min(from_start),
                _ => from_start,
            }
        };
        let mut best = (cost(first), first);
        for a in (lo..first).rev() {
            let c = cost(a);
            if c < best.0 {
                best = (c, a);
            }
        }
        best.1
    }

    /// Whether the anchor covers the steps `first..=last` (they lie within its consecutive
    /// powers).
    fn anchored(&self, first: u64, last: u64) -> bool {
        let sp = &self.sp;
        matches!(sp.anchor, Some(a) if sp.c_ok && a <= first && last - a < sp.tab.near() as u64)
    }

    /// The exact stress of probe `p` at `step` of the open stretch (module doc of
    /// [`Phasors`]): from the anchor when `step` is within its consecutive powers, else the
    /// anchor moves to `step`; the modes that are no phasor by their maps' powers from the
    /// stretch start.
    fn stress_at(&mut self, p: usize, step: u64) -> f64 {
        if !self.anchored(step, step) {
            self.anchor(self.anchor_for(step, step));
        }
        let sp = &self.sp;
        let q = step - sp.anchor.expect("anchored");
        let r = &self.rows[p];
        let mut x = sp.eq[p] + sp.tab.stress(r, &sp.dre, &sp.dim, q as usize);
        let d = step - self.st_step;
        for &j in &sp.other {
            if r[j] != 0.0 {
                x += r[j] * mode_u(&self.levels, j, self.st_u[j], self.st_v[j], d);
            }
        }
        x
    }
}

/// The maps over `2^l` steps, `l < LEVELS`, of the one-step maps `maps`.
fn level_maps(maps: &[ModeMap]) -> Vec<Maps> {
    let mut levels = vec![Maps::new(maps)];
    let mut pow = maps.to_vec();
    for _ in 1..LEVELS {
        pow = pow.iter().map(|a| a.then(a)).collect();
        levels.push(Maps::new(&pow));
    }
    levels
}

/// Mode `j`'s displacement `d` force-free steps after `(u, v)`, by its maps' powers in the
/// order of [`advance`].
fn mode_u(levels: &[Maps], j: usize, mut u: f64, mut v: f64, mut d: u64) -> f64 {
    let top = LEVELS - 1;
    let one = |l: &Maps, u: f64, v: f64| {
        let [a, b, c, e, f, g] = &l.c;
        (a[j] * u + b[j] * v + c[j], e[j] * u + f[j] * v + g[j])
    };
    while d >= 1 << top {
        (u, v) = one(&levels[top], u, v);
        d -= 1 << top;
    }
    for (l, level) in levels.iter().enumerate().take(top) {
        if (d >> l) & 1 == 1 {
            (u, v) = one(level, u, v);
        }
    }
    u
}

/// Advances `(u, v)` (the leading modes, as long as `u`) by `d` force-free steps: one level
/// per set bit of `d`, the top level repeatedly above it.
fn advance(levels: &[Maps], u: &mut [f64], v: &mut [f64], mut d: u64) {
    let top = LEVELS - 1;
    while d >= 1 << top {
        levels[top].apply(u, v);
        d -= 1 << top;
    }
    for (l, level) in levels.iter().enumerate().take(top) {
        if (d >> l) & 1 == 1 {
            level.apply(u, v);
        }
    }
}

/// Tracks the per-period probe extrema (see the module doc).
#[derive(Debug, Clone)]
pub(crate) struct ExtremaTracker {
    period_s: f64,
    /// The blows' start times when they are not the grid `k period_s` (`[blow_timing]`):
    /// period `k` then covers `[starts[k], starts[k + 1])`, `starts[0] = 0`.
    starts: Option<Vec<f64>>,
    /// The last start told by [`ExtremaTracker::blow_started`], and the launches told.
    last_start: f64,
    launches: u64,
    dt: f64,
    cur: ExtremaRecord,
    cur_started: bool,
    /// Finished records not yet delivered, oldest first (a short period between two blows
    /// can finish with the one before it in the same call).
    done: std::collections::VecDeque<ExtremaRecord>,
    refiner: Option<Refiner>,
    /// Probe stresses at the last observed step.
    last: Vec<f64>,
    /// Largest |stress| at any probe over the run, Pa.
    pub peak_abs_pa: f64,
    /// Periods reported.
    pub periods: u64,
    /// Steps evaluated by refinement over the run.
    pub refined_steps: u64,
}

impl ExtremaTracker {
    /// A tracker of `probes` probes for blow period `period_s` and step `dt`; `modal` when the
    /// engine jumps in modal coordinates.
    pub fn new(period_s: f64, dt: f64, probes: usize, modal: Option<ModalParts>) -> Self {
        let refiner = modal.map(|m| Refiner::new(m, probes, dt));
        let cur = ExtremaRecord {
            max_stress_pa: vec![f64::NEG_INFINITY; probes],
            min_stress_pa: vec![f64::INFINITY; probes],
            t_max_s: vec![0.0; probes],
            t_min_s: vec![0.0; probes],
            ..Default::default()
        };
        Self {
            period_s,
            starts: None,
            last_start: f64::NEG_INFINITY,
            launches: 0,
            dt,
            done: std::collections::VecDeque::new(),
            cur,
            cur_started: false,
            refiner,
            last: vec![0.0; probes],
            peak_abs_pa: 0.0,
            periods: 0,
            refined_steps: 0,
        }
    }

    /// Bound checks made and failed (only with [`verify_extrema_bounds`]).
    pub fn bound_checks(&self) -> (u64, u64) {
        self.refiner
            .as_ref()
            .map_or((0, 0), |r| (r.checks, r.violations))
    }

    /// Periods start at the blows' times `starts` (a prescribed train's, known before the
    /// loop) instead of the grid `k period_s`: period `k` holds the steps from blow `k` (in
    /// time order) to the next; the first period starts at 0 and so holds the steps before
    /// the first blow too. Blows all on the grid (to 1e-9 of a period) keep the grid.
    pub fn set_blow_starts(&mut self, starts: &[f64]) {
        let mut v: Vec<f64> = starts.to_vec();
        v.sort_by(f64::total_cmp);
        let on_grid = v
            .iter()
            .enumerate()
            .all(|(k, t)| (t - k as f64 * self.period_s).abs() <= 1e-9 * self.period_s);
        if on_grid {
            // A schedule without variability: the grid, as without `[blow_timing]`.
            self.starts = None;
            return;
        }
        if let Some(first) = v.first_mut() {
            *first = 0.0;
        }
        v.dedup();
        self.starts = Some(v);
    }

    /// The current blow started at `t_s` (a contact model's launch, told at every step): a new
    /// start opens the next period, as [`ExtremaTracker::set_blow_starts`] would have. While
    /// every launch so far is on the grid `k period_s` (to 1e-9 of a period: a schedule without
    /// variability) the grid stays, so such a run's records are the regular run's.
    pub fn blow_started(&mut self, t_s: f64) {
        if t_s == self.last_start {
            return;
        }
        self.last_start = t_s;
        let k = self.launches;
        self.launches += 1;
        match self.starts.as_mut() {
            None if (t_s - k as f64 * self.period_s).abs() <= 1e-9 * self.period_s => {}
            None => {
                // Off the grid from launch k on: the grid's starts so far, then this one.
                let mut v: Vec<f64> = (0..k).map(|i| i as f64 * self.period_s).collect();
                if v.is_empty() {
                    v.push(0.0);
                } else {
                    v.push(t_s);
                }
                self.starts = Some(v);
            }
            Some(v) => {
                if t_s > *v.last().unwrap_or(&0.0) {
                    v.push(t_s);
                }
            }
        }
    }

    fn period_of(&self, step: u64) -> u64 {
        let t = step as f64 * self.dt;
        match &self.starts {
            // A step at or after a start (to 1e-9 of a step) belongs to its period.
            Some(v) => v
                .partition_point(|&b| b <= t + 1e-9 * self.dt)
                .saturating_sub(1) as u64,
            // (`as` truncates, which is the floor of a number >= 0, and takes NaN and
            // negatives to 0: the libm `floor` call of the baseline target saved)
            None => (t / self.period_s + 1e-9) as u64,
        }
    }

    /// Start of period `k`, s.
    fn period_start(&self, k: u64) -> f64 {
        match &self.starts {
            Some(v) => v.get(k as usize).copied().unwrap_or(f64::INFINITY),
            None => k as f64 * self.period_s,
        }
    }

    /// The oldest finished record not yet delivered.
    pub fn take_finished(&mut self) -> Option<&ExtremaRecord> {
        self.done.front()
    }

    /// Marks the oldest finished record as delivered.
    pub fn clear_finished(&mut self) {
        self.done.pop_front();
    }

    /// The exact probe stresses `s` at `step` (every stepped step, sample and jump end) with
    /// the modal state `(u, v)` there; `jumped`: the length of the jump that ended at `step`
    /// (0: a step, or the start).
    pub fn observe(&mut self, step: u64, s: &[f64], jumped: u64, u: &[f64], v: &[f64]) {
        if jumped >= 2 {
            let last = std::mem::take(&mut self.last);
            self.after_jump(step, jumped, &last, s, u, v);
            self.last = last;
        }
        self.point(step, s);
        self.last.copy_from_slice(s);
    }

    /// An exact probe stress vector at `step`.
    fn point(&mut self, step: u64, s: &[f64]) {
        self.roll_to(step);
        let t = step as f64 * self.dt;
        for (p, &x) in s.iter().enumerate() {
            self.update(p, t, x);
        }
    }

    fn update(&mut self, p: usize, t: f64, x: f64) {
        let c = &mut self.cur;
        if x > c.max_stress_pa[p] {
            c.max_stress_pa[p] = x;
            c.t_max_s[p] = t;
        }
        if x < c.min_stress_pa[p] {
            c.min_stress_pa[p] = x;
            c.t_min_s[p] = t;
        }
    }

    /// Starts the period of `step` if it is later than the current one (finishing it).
    fn roll_to(&mut self, step: u64) {
        let k = self.period_of(step);
        if !self.cur_started {
            self.cur.period = k;
            self.cur_started = true;
            return;
        }
        if k > self.cur.period {
            self.finish(self.period_start(k));
            self.cur.period = k;
            self.cur_started = true;
        }
    }

    /// Finishes the current period at `t_end` (refining its listed intervals first).
    fn finish(&mut self, t_end: f64) {
        self.flush();
        if let Some(r) = self.refiner.as_mut() {
            for p in 0..r.mask.len() {
                let (x, n) = (self.cur.max_stress_pa[p], self.cur.min_stress_pa[p]);
                r.hint_max[p] = x - 0.1 * (x - n);
                r.hint_min[p] = n + 0.1 * (x - n);
            }
        }
        let k = self.cur.period;
        let mut rec = self.cur.clone();
        rec.t_s = t_end;
        rec.period_start_s = self.period_start(k);
        for p in 0..rec.max_stress_pa.len() {
            if rec.max_stress_pa[p].is_finite() {
                self.peak_abs_pa = self
                    .peak_abs_pa
                    .max(rec.max_stress_pa[p].abs())
                    .max(rec.min_stress_pa[p].abs());
            }
        }
        self.periods += 1;
        self.refined_steps += rec.refined_steps;
        self.done.push_back(rec);
        let c = &mut self.cur;
        c.max_stress_pa.fill(f64::NEG_INFINITY);
        c.min_stress_pa.fill(f64::INFINITY);
        c.refined_steps = 0;
    }

    /// The end of the run: finishes the last (partial) period at `t_end`.
    pub fn end(&mut self, t_end: f64) {
        if self.cur_started {
            self.finish(t_end);
            self.cur_started = false;
        }
    }

    /// The engine stepped (the force acts): the next jump opens a new force-free stretch.
    pub fn stepped(&mut self) {
        if let Some(r) = self.refiner.as_mut() {
            r.open = false;
        }
    }

    /// Before a jump from `step` with state `(u, v)`: opens a stretch if none is open (the
    /// intervals listed in the previous one are refined first) and takes the low part.
    pub fn before_jump(&mut self, step: u64, u: &[f64], v: &[f64]) {
        let Some(r) = self.refiner.as_mut() else {
            return;
        };
        if !r.open {
            if r.used > 0 {
                self.flush();
            }
            let r = self.refiner.as_mut().expect("refiner");
            r.open_stretch(step, u, v);
        }
        let r = self.refiner.as_mut().expect("refiner");
        r.jump_step = step;
        if step >= r.dec.step + DECAY_EVERY * r.max_jump {
            r.decay_to(step);
        }
        if r.cache_step == Some(step) {
            std::mem::swap(&mut r.la, &mut r.lb);
            std::mem::swap(&mut r.la_ph, &mut r.lb_ph);
        } else {
            r.low_values(u, v, false, true);
            for p in 0..r.la.len() {
                r.note_blocks(p, step, r.la[p].2);
            }
        }
    }

    /// After a jump of `m` steps ending at `step` with state `(u, v)`: `sa`, `sb` are the probe
    /// stresses at its ends (exact). Lists the interval if its bound can beat the period's
    /// extremum; refines at once an interval that crosses a period boundary.
    fn after_jump(&mut self, step: u64, m: u64, sa: &[f64], sb: &[f64], u: &[f64], v: &[f64]) {
        let Some(r) = self.refiner.as_mut() else {
            return;
        };
        let start = r.jump_step;
        debug_assert!(start + m == step && r.open, "jump {start} + {m} != {step}");
        // The block sums at the end only where the bound without them could beat the
        // extremum (the next interval then bounds from its other end).
        r.low_values(u, v, true, false);
        r.cache_step = Some(step);
        for p in 0..r.la.len() {
            if !r.la[p].2.is_finite() {
                if let Some(s0) = r.bl_step[p] {
                    // The last block sums of the stretch, grown to the interval's start.
                    r.la[p].2 = r.bl_val[p] + (start - s0) as f64 * 2.0 * r.bl_bd[p];
                }
            }
        }
        let i = r.used;
        r.c_step[i] = start;
        r.c_m[i] = m;
        let np = sa.len();
        let mut keep = r.verify;
        for p in 0..np {
            let within = (self.cur.max_stress_pa[p], self.cur.min_stress_pa[p]);
            let (mut hi, mut lo) = r.bound(p, m, sa[p], sb[p], Some(within));
            let beats = hi > self.cur.max_stress_pa[p].max(r.hint_max[p])
                || lo < self.cur.min_stress_pa[p].min(r.hint_min[p]);
            // (block sums at the end only where the start has none of its own: the interval
            // bounds from either end, the next one from this end; and only while a phasor
            // slot is free: without one the stretch's last block sums, grown, bound the
            // interval, see `PH_SLOTS`)
            if beats && !r.blk.is_empty() && r.la_ph[p] == NO_SLOT && r.ph_used < r.ph_cap {
                (r.lb[p].2, r.lb_ph[p]) = r.block_sum(p, u, v);
                r.note_blocks(p, step, r.lb[p].2);
                (hi, lo) = r.bound(p, m, sa[p], sb[p], None);
            }
            r.c_hi[i * np + p] = hi;
            r.c_lo[i * np + p] = lo;
            let beat = hi > self.cur.max_stress_pa[p] || lo < self.cur.min_stress_pa[p];
            keep |= beat;
            // The ends of a probe that cannot beat its extrema now never can in this period
            // (they only widen): the refinement reads them only for the probes that can
            // (or for every probe, when verifying).
            if !(beat || r.verify) {
                continue;
            }
            if r.c_ends.len() <= i * np + p {
                r.c_ends.resize((i + 1) * np, Ends::default());
            }
            r.c_ends[i * np + p] = Ends {
                sa: sa[p],
                sb: sb[p],
                ya: r.la[p].0,
                yb: r.lb[p].0,
                da: r.la[p].1,
                db: r.lb[p].1,
                ea: r.la[p].2,
                eb: r.lb[p].2,
                pa: r.la_ph[p],
                pb: r.lb_ph[p],
                el: r.el[p],
                ah: r.ah[p],
                dh: r.dh[p],
                bd: r.bd[p],
            };
        }
        if self.period_of(start + m - 1) != self.period_of(start) {
            self.refine(i, true);
            return;
        }
        if keep {
            let r = self.refiner.as_mut().expect("refiner");
            r.used += 1;
            if r.used == CANDS {
                self.flush();
            }
        }
    }

    /// Which probes interval `i`'s bound lets beat the extrema (into the mask); their count.
    fn mark(&mut self, i: usize) -> usize {
        let Some(r) = self.refiner.as_mut() else {
            return 0;
        };
        let c = &self.cur;
        let np = r.mask.len();
        let mut n = 0;
        for p in 0..np {
            let beat = r.verify
                || r.c_hi[i * np + p] > c.max_stress_pa[p]
                || r.c_lo[i * np + p] < c.min_stress_pa[p];
            r.mask[p] = beat;
            n += usize::from(beat);
        }
        n
    }

    /// Refines the listed intervals that can still beat the extrema, largest possible excess
    /// (relative to the probe's range so far) first.
    fn flush(&mut self) {
        let Some(mut r) = self.refiner.take() else {
            return;
        };
        let np = r.mask.len();
        let c = &self.cur;
        r.order.clear();
        for i in 0..r.used {
            let mut e = f64::NEG_INFINITY;
            for p in 0..np {
                e = e.max(c.excess(p, r.c_hi[i * np + p], r.c_lo[i * np + p]));
            }
            r.order.push((e, i));
        }
        // The most promising few first (they likely hold the extrema; largest excess first,
        // ties in step order), the rest in step order (the work state then advances by
        // short offsets): the few picked out without sorting the rest by excess.
        let by_excess =
            |a: &(f64, usize), b: &(f64, usize)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
        let k = (2 * np).min(r.order.len());
        if k < r.order.len() {
            r.order.select_nth_unstable_by(k, by_excess);
        }
        r.order[..k].sort_unstable_by(by_excess);
        r.order[k..].sort_unstable_by_key(|&(_, i)| i);
        let order = std::mem::take(&mut r.order);
        self.refiner = Some(r);
        for &(_, i) in &order {
            if self.mark(i) > 0 {
                self.refine(i, false);
            }
        }
        if let Some(r) = self.refiner.as_mut() {
            r.order = order;
            r.used = 0;
            r.clear_phasors();
        }
    }

    /// Refines interval `i`: [`ExtremaTracker::refine_every`] when `roll` or when verifying,
    /// else [`ExtremaTracker::refine_candidates`].
    fn refine(&mut self, i: usize, roll: bool) {
        let Some(verify) = self.refiner.as_ref().map(|r| r.verify) else {
            return;
        };
        if roll || verify {
            self.refine_every(i, roll);
        } else {
            self.refine_candidates(i);
        }
    }

    /// The probes of the mask at the interior steps of interval `i` whose per-step bound
    /// ([`Refiner::step_bound`], from the low modes stepped alone) can beat their extrema;
    /// those steps (from the first to the last of them) are evaluated exactly, the others
    /// cannot hold an extremum.
    fn refine_candidates(&mut self, i: usize) {
        let Some(mut r) = self.refiner.take() else {
            return;
        };
        let (step, m) = (r.c_step[i], r.c_m[i]);
        let (np, nl) = (r.mask.len(), r.nl);
        // the high part's bounds at each step; a probe that cannot beat its extrema with the
        // low part's Hermite bound there needs no stepping
        let mut left = 0;
        for p in 0..np {
            if r.mask[p] {
                r.high_bounds(i, p, m);
                let (max, min) = (self.cur.max_stress_pa[p], self.cur.min_stress_pa[p]);
                r.mask[p] = r.may_beat(i, p, m, max, min);
                left += usize::from(r.mask[p]);
            }
        }
        if left == 0 {
            self.refiner = Some(r);
            return;
        }
        r.rebuild_low(step);
        // every interior step with the low part of the mask's probes, then the candidate
        // steps (any probe) in order, and per step the probes that are
        for q in 1..m {
            r.levels[0].apply(&mut r.lu, &mut r.lv);
            let k = (q - 1) as usize;
            r.csteps[k] = q;
            for p in 0..np {
                r.cmask[k * np + p] = r.mask[p];
                if r.mask[p] {
                    r.cyl[k * np + p] = dot4(&r.rows[p][..nl], &r.lu);
                }
            }
        }
        let mut count = r.filter_candidates(m.saturating_sub(1) as usize, &self.cur);
        r.l_step = Some(step + m.saturating_sub(1));
        if count == 0 {
            self.refiner = Some(r);
            return;
        }
        // The most promising candidate first (largest excess of its bound over the extrema,
        // relative to the probe's range), then the others that can still beat the extrema it
        // may have raised. Each from the phasors anchored at or before the first candidate
        // (moved there unless the anchor covers every candidate): one pass per probe and step,
        // no state advanced.
        let (first, last) = (step + r.csteps[0], step + r.csteps[count - 1]);
        if !r.anchored(first, last) {
            r.anchor(r.anchor_for(first, last));
        }
        let mut evaluated = 0;
        if count > 1 {
            let mut best = (f64::NEG_INFINITY, 0);
            for k in 0..count {
                for p in 0..np {
                    if r.cmask[k * np + p] {
                        let (hi, lo) = r.step_bound(p, r.csteps[k], r.cyl[k * np + p]);
                        let e = self.cur.excess(p, hi, lo);
                        if e > best.0 {
                            best = (e, k);
                        }
                    }
                }
            }
            let kb = best.1;
            let t = (step + r.csteps[kb]) as f64 * self.dt;
            for p in 0..np {
                if r.cmask[kb * np + p] {
                    let x = r.stress_at(p, step + r.csteps[kb]);
                    self.update(p, t, x);
                    r.cmask[kb * np + p] = false;
                }
            }
            evaluated += 1;
            // the candidates that can still beat the (raised) extrema
            count = r.filter_candidates(count, &self.cur);
        }
        // the exact values at those steps alone
        for k in 0..count {
            let q = r.csteps[k];
            let t = (step + q) as f64 * self.dt;
            for p in 0..np {
                if r.cmask[k * np + p] {
                    let x = r.stress_at(p, step + q);
                    self.update(p, t, x);
                }
            }
        }
        self.cur.refined_steps += (count + evaluated) as u64;
        self.refiner = Some(r);
    }

    /// Evaluates the interior steps of interval `i`: every probe when `roll` (the interval
    /// crosses a period boundary: values first, then the periods roll as they go, which may
    /// flush the finished period), else the probes of the mask. The values come from the
    /// phasors ([`Refiner::stress_at`]); when verifying, from the work state stepped over
    /// the interval, checked against the phasors and the bounds.
    fn refine_every(&mut self, i: usize, roll: bool) {
        let Some(mut r) = self.refiner.take() else {
            return;
        };
        if roll {
            r.mask.fill(true);
        }
        let (step, m) = (r.c_step[i], r.c_m[i]);
        let np = r.mask.len();
        let stepped = r.verify;
        if stepped {
            for p in 0..np {
                r.high_bounds(i, p, m);
            }
            r.rebuild(step);
            r.w_step = Some(step + m.saturating_sub(1));
        }
        let mut vals = if roll {
            std::mem::take(&mut r.vals)
        } else {
            Vec::new()
        };
        for q in 1..m {
            if stepped {
                if let Some(full) = &r.full {
                    full[0].apply(&mut r.wu, &mut r.wv);
                }
            }
            let t = (step + q) as f64 * self.dt;
            for p in 0..np {
                if !r.mask[p] {
                    continue;
                }
                let x = if stepped {
                    dot4(&r.rows[p], &r.wu)
                } else {
                    r.stress_at(p, step + q)
                };
                if stepped {
                    // the phasors' value at the step (the refinement's) against the stepped
                    let xp = r.stress_at(p, step + q);
                    r.checks += 1;
                    let agree = (xp - x).abs() <= r.margin[p];
                    r.violations += u64::from(!agree);
                    let (hi, lo) = (r.c_hi[i * np + p], r.c_lo[i * np + p]);
                    let yl = dot4(&r.rows[p][..r.nl], &r.wu[..r.nl]);
                    let (sh, sl) = r.step_bound(p, q, yl);
                    let (ph, pl) = r.pre_bound(i, p, q, m);
                    r.checks += 3;
                    r.violations += u64::from(!(x <= hi && x >= lo));
                    r.violations += u64::from(!(x <= sh && x >= sl));
                    r.violations += u64::from(!(x <= ph && x >= pl));
                }
                if roll {
                    vals[(q as usize - 1) * np + p] = x;
                } else {
                    self.update(p, t, x);
                }
            }
        }
        self.cur.refined_steps += m.saturating_sub(1);
        self.refiner = Some(r);
        if roll {
            for q in 1..m {
                self.roll_to(step + q);
                let t = (step + q) as f64 * self.dt;
                for p in 0..np {
                    self.update(p, t, vals[(q as usize - 1) * np + p]);
                }
            }
            if let Some(r) = self.refiner.as_mut() {
                r.vals = vals;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The groups' decay bounds every member's amplitude after `n` force-free steps of its
    /// map (modal damping 1e-3 and Rayleigh damping, which is not monotone in the mode
    /// number, with an overdamped mode), and it is the slowest member's own decay to the
    /// construction's slack (`1e-12` and `1e-9` of the exponent): a decay 0.1 % too fast
    /// fails.
    #[test]
    fn group_decay_bounds_the_amplitudes() {
        let dt = 5e-6;
        let k: Vec<f64> = (0..60).map(|j| (4000.0 * j as f64).powi(2)).collect();
        for damping in ["modal", "rayleigh"] {
            let mut c: Vec<f64> = k
                .iter()
                .map(|&k| match damping {
                    "modal" => 2e-3 * k.sqrt(),
                    _ => 40.0 + 1.6e-9 * k,
                })
                .collect();
            // mode 1 overdamped (distinct real eigenvalues)
            c[1] = 3.0 * k[1].sqrt();
            let maps: Vec<ModeMap> = (0..60)
                .map(|j| ModeMap::newmark(k[j], c[j], 0.0, 0.25, 0.5, dt))
                .collect();
            let kind: Vec<Kind> = (0..60).map(|j| kind_of(&maps[j], k[j], c[j])).collect();
            assert!(
                matches!(kind[1], Kind::Real { .. }),
                "{damping}: {:?}",
                kind[1]
            );
            let nl = 17;
            let (grp, lnr) = decay_groups(&maps, &kind, nl);
            assert_eq!(grp.len(), lnr.len() + 1);
            assert!(
                grp.contains(&nl),
                "{damping}: the low part's groups end at nl"
            );
            for n in [1_u64, 700, 9000] {
                for g in 0..lnr.len() {
                    let f = ((n as f64) * lnr[g]).exp() * (1.0 + 1e-12);
                    let mut tightest = f64::INFINITY;
                    for j in grp[g]..grp[g + 1] {
                        let mp = &maps[j];
                        let (mut u, mut v) = (1e-3 * (j as f64).cos(), 0.7 * (j as f64).sin());
                        let a0 = amplitude(kind[j], mp, u, v);
                        for _ in 0..n {
                            (u, v) = (mp.uu * u + mp.uv * v, mp.vu * u + mp.vv * v);
                        }
                        let an = amplitude(kind[j], mp, u, v);
                        assert!(
                            an <= a0 * f,
                            "{damping} mode {j} n {n}: {an:e} > {:e}",
                            a0 * f
                        );
                        // the group's factor against this mode's own |lambda|^n
                        let rho = match kind[j] {
                            Kind::Osc { lr, li, .. } => lr.hypot(li),
                            Kind::Real { l1, l2 } => l1.abs().max(l2.abs()),
                            _ => 1.0,
                        };
                        tightest = tightest.min(f / rho.powf(n as f64) - 1.0);
                    }
                    // (the construction's slack: 1e-12, and 1e-9 of the exponent)
                    let slack = 2e-12 + 1.01e-9 * n as f64 * lnr[g].abs();
                    assert!(
                        (0.0..=slack).contains(&tightest),
                        "{damping} group {g} n {n}: slowest member {tightest:e} below"
                    );
                }
            }
        }
    }

    /// The vectorised terms of a stretch equal the per-mode formulas of the general path (a
    /// rigid-body mode, low and high oscillating modes; amplitudes from 1e-200 to 1e200, where
    /// the squares leave the range and `hypot` takes over) to a few roundings.
    #[test]
    fn stretch_terms_match_the_per_mode_formulas() {
        let dt = 1e-5;
        let k: Vec<f64> = (0..40).map(|j| (2000.0 * j as f64).powi(2)).collect();
        let c: Vec<f64> = k.iter().map(|k| 2e-3 * k.sqrt()).collect();
        let maps: Vec<ModeMap> = (0..40)
            .map(|j| ModeMap::newmark(k[j], c[j], 0.0, 0.25, 0.5, dt))
            .collect();
        let kind: Vec<Kind> = (0..40).map(|j| kind_of(&maps[j], k[j], c[j])).collect();
        let (nl, max_jump) = (12, 18);
        let form = StretchForm::new(&maps, &kind, nl, max_jump).expect("osc and a low rigid mode");
        let mm = max_jump as f64;
        for scale in [1e-200, 1e-3, 1.0, 1e200] {
            let u: Vec<f64> = (0..40).map(|j| scale * (j as f64 * 0.7).sin()).collect();
            let v: Vec<f64> = (0..40)
                .map(|j| scale * 3e3 * (j as f64 * 1.3).cos())
                .collect();
            let ueq = vec![0.0; 40];
            let mut t: [Vec<f64>; 4] = std::array::from_fn(|_| vec![f64::NAN; 40]);
            let [te, ta, td, ts] = &mut t;
            form.terms(&u, &v, &ueq, [te, ta, td, ts]);
            for j in 0..40 {
                let amp = amplitude(kind[j], &maps[j], u[j], v[j]);
                let (e, a, d) = match kind[j] {
                    Kind::Osc { curv, .. } if j < nl => (amp * curv * curv / 384.0, 0.0, 0.0),
                    Kind::Osc { curv, .. } => (0.0, amp, amp * (2.0f64).min(mm * mm * curv / 8.0)),
                    _ => (0.0, 0.0, 0.0),
                };
                let close = |x: f64, y: f64| (x - y).abs() <= 1e-14 * y.abs();
                assert!(
                    close(te[j], e),
                    "scale {scale:e} mode {j}: te {} vs {e}",
                    te[j]
                );
                assert!(
                    close(ta[j], a),
                    "scale {scale:e} mode {j}: ta {} vs {a}",
                    ta[j]
                );
                assert!(
                    close(td[j], d),
                    "scale {scale:e} mode {j}: td {} vs {d}",
                    td[j]
                );
                assert!(
                    close(ts[j], amp + u[j].abs()),
                    "scale {scale:e} mode {j}: ts"
                );
            }
        }
        // a mode without a bound leaves the general path in charge
        let mut unbounded = kind.clone();
        unbounded[20] = Kind::Unbounded;
        assert!(StretchForm::new(&maps, &unbounded, nl, max_jump).is_none());
    }
}
