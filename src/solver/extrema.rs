//! Per-blow-period probe extrema exact to the integration step, however sparse the output
//! samples, and the stress envelope along the string (`docs/physics.md` §6 "Finite elements and
//! time integration": the Newmark recurrence of one mode).
//!
//! A blow period `k` covers the steps with `t_n = n dt` in `[k T, (k + 1) T)`. For each period
//! and probe the tracker records `max_n sigma_p(t_n)` and `min_n sigma_p(t_n)` over *every* step
//! of the period, with their times.
//!
//! * Where the engine steps (physical formulation; modal while the force acts, contact, the
//!   alpha methods) the probe stresses are evaluated at every step.
//! * Where the modal engine jumps over a force-free interval of `m <= M` steps (`M` = the
//!   sample stride), mode `j` follows the affine recurrence `z_{i+1} = G_j z_i + h_j`; with
//!   complex eigenvalues `rho e^{+-i theta}` its displacement is
//!   `u_i = u_eq + Re(C_j lambda^i)`, `u_eq = f_j / k_j`. The continuous interpolant
//!   `g(s) = Re(C_j lambda^s)` has `|g''| <= |C_j| (ln² rho + theta²)`, so between the interval
//!   ends every step's value lies within
//!   `d_j = |C_j| min(2, M² (ln² rho + theta²) / 8)` of the chord (the linear interpolation
//!   error bound; `2 |C_j|` bounds any excursion). `|C_j|` only decays while the force is zero
//!   (`rho <= 1`), so `D_p = sum_j |r_pj| d_j` (`r_p`: the probe's stress row), computed once
//!   at the start of each force-free stretch, bounds the stress between the sampled ends
//!   `s_a`, `s_b` of every interval of the stretch: `sigma <= max(s_a, s_b) + D_p`,
//!   `sigma >= min(s_a, s_b) - D_p`. An interval whose bound cannot beat the period's extremum
//!   known so far is skipped; the others are kept (their start state copied) and refined at the
//!   end of the period (or when the pool is full), best bound first, by iterating the one-step
//!   map and evaluating the probe at each step. Skipped intervals cannot hold the extremum, so
//!   the result is the extremum over every step (to the rounding of the recurrence, ~1e-13
//!   relative). Modes with real eigenvalues (overdamped) use `d_j = 2 (|A| + |B|)` of
//!   `u_i - u_eq = A lambda_1^i + B lambda_2^i`; a mode without a bound (`k_j = 0` with damping,
//!   a double real root) makes `D_p` infinite and every interval is refined (exact, slower).
//!
//! The envelope (max tension, max compression per field node, with times) is taken at the
//! field snapshots: exact at the nodes for the snapshot times only (see `/envelope`).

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

/// Max tension and max compression at every field node over the run (the `/envelope`
/// message), from the field snapshots.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EnvelopeRecord {
    /// Time of the message (end of the run), s.
    pub t_s: f64,
    /// Node index of each field node.
    pub node_index: Vec<usize>,
    /// Largest stress (tension positive) per node, Pa (`<= 0` if never in tension).
    pub max_tension_pa: Vec<f64>,
    /// Its time, s.
    pub t_max_tension_s: Vec<f64>,
    /// Largest compression per node as a positive number, Pa (`-min stress`).
    pub max_compression_pa: Vec<f64>,
    /// Its time, s.
    pub t_max_compression_s: Vec<f64>,
    /// Field snapshots the envelope is taken over.
    pub snapshots: u64,
}

impl EnvelopeRecord {
    /// An empty envelope over `nodes`.
    pub fn new(node_index: Vec<usize>) -> Self {
        let n = node_index.len();
        Self {
            t_s: 0.0,
            node_index,
            max_tension_pa: vec![f64::NEG_INFINITY; n],
            t_max_tension_s: vec![0.0; n],
            max_compression_pa: vec![f64::NEG_INFINITY; n],
            t_max_compression_s: vec![0.0; n],
            snapshots: 0,
        }
    }

    /// Adds a snapshot.
    pub fn update(&mut self, t_s: f64, stress_pa: &[f64]) {
        for (j, &s) in stress_pa.iter().enumerate().take(self.node_index.len()) {
            if s > self.max_tension_pa[j] {
                self.max_tension_pa[j] = s;
                self.t_max_tension_s[j] = t_s;
            }
            if -s > self.max_compression_pa[j] {
                self.max_compression_pa[j] = -s;
                self.t_max_compression_s[j] = t_s;
            }
        }
        self.snapshots += 1;
        self.t_s = t_s;
    }
}

/// One mode's force-free one-step map `u' = uu u + uv v + u1`, `v' = vu u + vv v + v1`.
#[derive(Debug, Clone, Copy)]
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

/// A kept interval: its start step, length and start state.
#[derive(Debug, Clone)]
struct Slot {
    step: u64,
    m: u64,
    u: Vec<f64>,
    v: Vec<f64>,
    hi: Vec<f64>,
    lo: Vec<f64>,
}

/// Refinement machinery of the modal engine.
#[derive(Debug, Clone)]
struct Refiner {
    rows: Vec<Vec<f64>>,
    abs_rows: Vec<Vec<f64>>,
    maps: Vec<ModeMap>,
    /// Per mode: `(u_eq, lambda_re, lambda_im or NaN for real, g factor or -1 for real)`.
    k: Vec<f64>,
    c: Vec<f64>,
    f: Vec<f64>,
    max_jump: u64,
    dt: f64,
    /// `d_j` scratch.
    d: Vec<f64>,
    /// Deviation bound per probe for the current stretch (infinite outside one).
    dev: Vec<f64>,
    slots: Vec<Slot>,
    used: usize,
    wu: Vec<f64>,
    wv: Vec<f64>,
    /// Values of a crossing interval, `max_jump x probes`.
    vals: Vec<f64>,
}

/// Intervals kept per period before a flush.
const SLOTS: usize = 32;

/// Tracks the per-period probe extrema (see the module doc).
#[derive(Debug, Clone)]
pub(crate) struct ExtremaTracker {
    period_s: f64,
    dt: f64,
    cur: ExtremaRecord,
    cur_started: bool,
    done: Option<ExtremaRecord>,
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
        let refiner = modal.map(|m| {
            let nm = m.k.len();
            let maps = (0..nm)
                .map(|j| ModeMap::newmark(m.k[j], m.c[j], m.f[j], m.beta, m.gamma, dt))
                .collect();
            let slot = Slot {
                step: 0,
                m: 0,
                u: vec![0.0; nm],
                v: vec![0.0; nm],
                hi: vec![0.0; probes],
                lo: vec![0.0; probes],
            };
            Refiner {
                abs_rows: m
                    .stress_rows
                    .iter()
                    .map(|r| r.iter().map(|x| x.abs()).collect())
                    .collect(),
                rows: m.stress_rows,
                maps,
                k: m.k,
                c: m.c,
                f: m.f,
                max_jump: m.max_jump.max(1),
                dt,
                d: vec![0.0; nm],
                dev: vec![f64::INFINITY; probes],
                slots: vec![slot; SLOTS + 1],
                used: 0,
                wu: vec![0.0; nm],
                wv: vec![0.0; nm],
                vals: vec![0.0; m.max_jump.max(1) as usize * probes],
            }
        });
        let cur = ExtremaRecord {
            max_stress_pa: vec![f64::NEG_INFINITY; probes],
            min_stress_pa: vec![f64::INFINITY; probes],
            t_max_s: vec![0.0; probes],
            t_min_s: vec![0.0; probes],
            ..Default::default()
        };
        Self {
            period_s,
            dt,
            done: None,
            cur,
            cur_started: false,
            refiner,
            last: vec![0.0; probes],
            peak_abs_pa: 0.0,
            periods: 0,
            refined_steps: 0,
        }
    }

    fn period_of(&self, step: u64) -> u64 {
        ((step as f64 * self.dt) / self.period_s + 1e-9)
            .floor()
            .max(0.0) as u64
    }

    /// The finished period's record, if one finished with the last call.
    pub fn take_finished(&mut self) -> Option<&ExtremaRecord> {
        self.done.as_ref()
    }

    /// Marks the finished record as delivered.
    pub fn clear_finished(&mut self) {
        self.done = None;
    }

    /// The exact probe stresses `s` at `step` (every stepped step, sample and jump end);
    /// `jumped`: the length of the jump that ended at `step` (0: a step, or the start).
    pub fn observe(&mut self, step: u64, s: &[f64], jumped: u64) {
        if jumped >= 2 {
            let last = std::mem::take(&mut self.last);
            self.after_jump(jumped, &last, s);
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
            self.finish(k as f64 * self.period_s);
            self.cur.period = k;
            self.cur_started = true;
        }
    }

    /// Finishes the current period at `t_end` (refining its kept intervals first).
    fn finish(&mut self, t_end: f64) {
        self.flush();
        let k = self.cur.period;
        let mut rec = self.cur.clone();
        rec.t_s = t_end;
        rec.period_start_s = k as f64 * self.period_s;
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
        self.done = Some(rec);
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

    /// The engine stepped (the force acts): the next jump starts a new force-free stretch.
    pub fn stepped(&mut self) {
        if let Some(r) = self.refiner.as_mut() {
            r.dev.fill(f64::INFINITY);
        }
    }

    /// Before a jump from `step` with state `(u, v)`: copies the start state into the free
    /// slot (and computes the stretch's bound if a stretch starts).
    pub fn before_jump(&mut self, step: u64, u: &[f64], v: &[f64]) {
        let Some(r) = self.refiner.as_mut() else {
            return;
        };
        if r.dev.first().is_some_and(|d| d.is_infinite()) {
            r.stretch_bound(u, v);
        }
        let s = &mut r.slots[r.used];
        s.step = step;
        s.u.copy_from_slice(u);
        s.v.copy_from_slice(v);
    }

    /// After a jump of `m` steps from the step given to [`Self::before_jump`]: `sa`, `sb` are
    /// the probe stresses at its ends (exact). Keeps the interval if its bound can beat the
    /// period's extremum; refines at once an interval that crosses a period boundary.
    fn after_jump(&mut self, m: u64, sa: &[f64], sb: &[f64]) {
        let Some(r) = self.refiner.as_mut() else {
            return;
        };
        if m < 2 {
            return;
        }
        let slot_i = r.used;
        let step = r.slots[slot_i].step;
        let crosses = self.period_of(step + m - 1) != self.period_of(step);
        let r = self.refiner.as_mut().expect("refiner");
        let mut keep = false;
        {
            let s = &mut r.slots[slot_i];
            s.m = m;
            for p in 0..sa.len() {
                s.hi[p] = sa[p].max(sb[p]) + r.dev[p];
                s.lo[p] = sa[p].min(sb[p]) - r.dev[p];
                keep |= s.hi[p] > self.cur.max_stress_pa[p] || s.lo[p] < self.cur.min_stress_pa[p];
            }
        }
        if crosses {
            self.refine_slot(slot_i, true);
            return;
        }
        if keep {
            let r = self.refiner.as_mut().expect("refiner");
            r.used += 1;
            if r.used == SLOTS {
                self.flush();
            }
        }
    }

    /// Refines the kept intervals that can still beat the extrema, largest possible excess
    /// first (all probes of an interval at once: one propagation, one row per probe).
    fn flush(&mut self) {
        let Some(r) = self.refiner.as_ref() else {
            return;
        };
        let used = r.used;
        loop {
            let r = self.refiner.as_ref().expect("refiner");
            let c = &self.cur;
            let excess = |i: usize| -> f64 {
                let s = &r.slots[i];
                let mut e = f64::NEG_INFINITY;
                for p in 0..s.hi.len() {
                    let scale = c.max_stress_pa[p]
                        .abs()
                        .max(c.min_stress_pa[p].abs())
                        .max(1.0);
                    e = e
                        .max((s.hi[p] - c.max_stress_pa[p]) / scale)
                        .max((c.min_stress_pa[p] - s.lo[p]) / scale);
                }
                e
            };
            let best = (0..used)
                .map(|i| (i, excess(i)))
                .filter(|&(_, e)| e > 0.0)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            let Some((i, _)) = best else { break };
            self.refine_slot(i, false);
        }
        if let Some(r) = self.refiner.as_mut() {
            r.used = 0;
        }
    }

    /// Evaluates the interior steps of slot `i` for every probe; `roll`: the interval may
    /// cross a period boundary (values are computed first, then the periods roll as they go).
    fn refine_slot(&mut self, i: usize, roll: bool) {
        let Some(mut r) = self.refiner.take() else {
            return;
        };
        let (step, m) = (r.slots[i].step, r.slots[i].m);
        r.wu.copy_from_slice(&r.slots[i].u);
        r.wv.copy_from_slice(&r.slots[i].v);
        let probes = r.rows.len();
        let mut vals = std::mem::take(&mut r.vals);
        for q in 1..m {
            r.step_work();
            for p in 0..probes {
                vals[(q as usize - 1) * probes + p] = super::driver::dot4(&r.rows[p], &r.wu);
            }
        }
        let s = &mut r.slots[i];
        s.hi.fill(f64::NEG_INFINITY);
        s.lo.fill(f64::INFINITY);
        self.refiner = Some(r);
        for q in 1..m {
            if roll {
                self.roll_to(step + q);
            }
            let t = (step + q) as f64 * self.dt;
            for p in 0..probes {
                self.update(p, t, vals[(q as usize - 1) * probes + p]);
            }
        }
        self.cur.refined_steps += m.saturating_sub(1);
        if let Some(r) = self.refiner.as_mut() {
            r.vals = vals;
        }
    }
}

impl Refiner {
    /// One force-free step of the work state.
    fn step_work(&mut self) {
        for ((u, v), mp) in self.wu.iter_mut().zip(self.wv.iter_mut()).zip(&self.maps) {
            let (x, y) = (*u, *v);
            *u = mp.uu * x + mp.uv * y + mp.u1;
            *v = mp.vu * x + mp.vv * y + mp.v1;
        }
    }

    /// The stretch's deviation bound `D_p` from the state at its start (module doc).
    fn stretch_bound(&mut self, u: &[f64], v: &[f64]) {
        let mm = self.max_jump as f64;
        let dt = self.dt;
        for j in 0..self.maps.len() {
            self.d[j] = mode_bound(
                &self.maps[j],
                self.k[j],
                self.c[j],
                self.f[j],
                u[j],
                v[j],
                mm,
                dt,
            );
        }
        for p in 0..self.rows.len() {
            let mut s = 0.0;
            for (a, d) in self.abs_rows[p].iter().zip(&self.d) {
                if *a != 0.0 {
                    s += a * d;
                }
            }
            // Rounding of the sum and of the recurrence: a relative margin.
            self.dev[p] = if s.is_finite() {
                s * (1.0 + 1e-9) + 1e-300
            } else {
                f64::INFINITY
            };
        }
    }
}

/// `d_j` of one mode (module doc): how far any step of a force-free interval of at most `mm`
/// steps lies from the chord of its ends, from the state `(u, v)` at the stretch start.
#[allow(clippy::too_many_arguments)]
fn mode_bound(mp: &ModeMap, k: f64, c: f64, f: f64, u: f64, v: f64, mm: f64, dt: f64) -> f64 {
    if k == 0.0 {
        // Rigid-body mode: exactly quadratic in time when undamped.
        return if c == 0.0 {
            f.abs() * dt * dt * mm * mm / 8.0
        } else {
            f64::INFINITY
        };
    }
    let x0 = u - f / k;
    let x1 = mp.uu * x0 + mp.uv * v;
    let tr = mp.uu + mp.vv;
    let det = mp.uu * mp.vv - mp.uv * mp.vu;
    let disc = 0.25 * tr * tr - det;
    if disc < 0.0 {
        let (lr, li) = (0.5 * tr, (-disc).sqrt());
        let rho = det.sqrt();
        if rho > 1.0 + 1e-9 {
            return f64::INFINITY;
        }
        let theta = li.atan2(lr);
        let b = (x0 * lr - x1) / li;
        let amp = x0.hypot(b);
        let curv = rho.ln().powi(2) + theta * theta;
        amp * (2.0f64).min(mm * mm * curv / 8.0)
    } else {
        let s = disc.sqrt();
        let (l1, l2) = (0.5 * tr + s, 0.5 * tr - s);
        if l1.abs() > 1.0 + 1e-9 || l2.abs() > 1.0 + 1e-9 || s == 0.0 {
            return f64::INFINITY;
        }
        let bb = (x1 - l1 * x0) / (l2 - l1);
        let aa = x0 - bb;
        2.0 * (aa.abs() + bb.abs())
    }
}
