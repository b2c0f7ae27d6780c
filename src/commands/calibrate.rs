//! `dthsim calibrate SCENARIO`: fits the rock and contact stiffnesses of the scenario's
//! `[contact]` model so that the force it puts on the string matches a target pulse (the
//! scenario's `[excitation]`, by default the paper's Eq. 22) in duration, peak, impulse and
//! shape.
//!
//! For one blow (0.35 ms) the string is a semi-infinite rod: its bottom end answers a force
//! `F` with velocity `v = F / Z`, `Z = A sqrt(E rho)` of the bottom section (no reflection
//! returns within `2 l / a`, 50 ms at 128 m). Integrated with the trapezoidal rule like the
//! bodies, this gives the affine response `u = u_n + dt v_n / 2 + (dt / 2Z) F`, `v = F / Z`
//! the contact model needs. The simulated pulse is `-F_string` (see `crate::contact` for the
//! sign mapping of the paper's `F = F_b - F_a`).
//!
//! Objective (dimensionless): `e_T² + e_P² + e_I² + e_S²`, the relative errors of duration,
//! peak and impulse and the relative L2 shape error after aligning the pulse starts. It is
//! minimised by Nelder-Mead in the logarithms of `k1`, `k2/k1 - 1`, `k_a` and `k_bs`
//! (positive, `k2 >= k1` by construction). Piston, bit, impact velocity and gaps are kept.

use crate::contact::{ContactModel, ContactSpec};
use crate::scenario::Scenario;
use crate::solver::BottomLoad;

use super::CommandError;

/// Features of a pulse.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PulseFeatures {
    /// From the first to the last positive sample of the main pulse, s.
    pub duration_s: f64,
    /// Largest value, N.
    pub peak_n: f64,
    /// Integral of the positive part, N s.
    pub impulse_n_s: f64,
}

/// Result of a calibration.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The fitted model.
    pub spec: ContactSpec,
    /// Target features.
    pub target: PulseFeatures,
    /// Features of the fitted model's pulse.
    pub fitted: PulseFeatures,
    /// Relative L2 shape error after aligning the starts.
    pub shape_error: f64,
    /// Objective value (sum of the four squared relative errors).
    pub residual: f64,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Time step of the single-blow simulations, s.
    pub dt_s: f64,
}

fn features(samples: &[f64], dt: f64) -> (PulseFeatures, usize) {
    let first = samples.iter().position(|&f| f > 0.0).unwrap_or(0);
    // the main pulse ends at the first return to zero after the first positive sample
    let len = samples[first..]
        .iter()
        .position(|&f| f <= 0.0)
        .unwrap_or(samples.len() - first);
    let main = &samples[first..first + len];
    (
        PulseFeatures {
            duration_s: len as f64 * dt,
            peak_n: main.iter().fold(0.0f64, |m, &x| m.max(x)),
            impulse_n_s: samples.iter().map(|&f| f.max(0.0)).sum::<f64>() * dt,
        },
        first,
    )
}

/// One blow against the impedance `z_n_s_m`; `-F_string` at every step.
fn single_blow(
    spec: &ContactSpec,
    z_n_s_m: f64,
    dt: f64,
    steps: usize,
    out: &mut Vec<f64>,
) -> Option<()> {
    let mut m = ContactModel::new(spec, dt).ok()?;
    out.clear();
    let (mut u, mut v) = (0.0, 0.0);
    m.solve(0.0, 0.0, 0.0, 0.0, 0.0).ok()?;
    out.push(0.0);
    for n in 1..=steps {
        let f = m
            .solve(
                n as f64 * dt,
                u + 0.5 * dt * v,
                0.5 * dt / z_n_s_m,
                0.0,
                1.0 / z_n_s_m,
            )
            .ok()?;
        u += 0.5 * dt * (v + f / z_n_s_m);
        v = f / z_n_s_m;
        out.push(-f);
    }
    Some(())
}

fn with_params(base: &ContactSpec, p: &[f64; 4]) -> ContactSpec {
    let mut s = *base;
    s.rock.loading_stiffness_n_m = p[0].exp();
    s.rock.unloading_stiffness_n_m = p[0].exp() * (1.0 + p[1].exp());
    s.piston_bit.stiffness_n_m = p[2].exp();
    s.bit_string.stiffness_n_m = p[3].exp();
    // one blow only
    s.period_s = 1e3;
    s
}

/// Nelder-Mead on `f` from `x0` with initial steps `step`; returns the best point and value.
#[allow(clippy::needless_range_loop)] // small dense index arithmetic
fn nelder_mead(
    f: &mut dyn FnMut(&[f64; 4]) -> f64,
    x0: [f64; 4],
    step: f64,
    max_evals: usize,
) -> ([f64; 4], f64, usize) {
    let mut pts: Vec<([f64; 4], f64)> = Vec::with_capacity(5);
    pts.push((x0, f(&x0)));
    for i in 0..4 {
        let mut x = x0;
        x[i] += step;
        pts.push((x, f(&x)));
    }
    let mut evals = 5;
    let comb = |a: &[f64; 4], b: &[f64; 4], t: f64| -> [f64; 4] {
        let mut r = [0.0; 4];
        for i in 0..4 {
            r[i] = a[i] + t * (b[i] - a[i]);
        }
        r
    };
    while evals < max_evals {
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (pts[4].1 - pts[0].1).abs() <= 1e-10 * (1.0 + pts[0].1.abs()) {
            break;
        }
        let mut c = [0.0; 4];
        for p in &pts[..4] {
            for i in 0..4 {
                c[i] += p.0[i] / 4.0;
            }
        }
        let worst = pts[4];
        let xr = comb(&c, &worst.0, -1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < pts[0].1 {
            let xe = comb(&c, &worst.0, -2.0);
            let fe = f(&xe);
            evals += 1;
            pts[4] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < pts[3].1 {
            pts[4] = (xr, fr);
        } else {
            let xc = comb(&c, &worst.0, 0.5);
            let fc = f(&xc);
            evals += 1;
            if fc < worst.1 {
                pts[4] = (xc, fc);
            } else {
                let best = pts[0].0;
                for p in pts.iter_mut().skip(1) {
                    p.0 = comb(&best, &p.0, 0.5);
                    p.1 = f(&p.0);
                    evals += 1;
                }
            }
        }
    }
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    (pts[0].0, pts[0].1, evals)
}

/// Fits the scenario's contact model to its excitation pulse.
pub fn calibrate(s: &Scenario, max_evaluations: usize) -> Result<Calibration, CommandError> {
    let base = s.contact.ok_or_else(|| CommandError::Usage {
        flag: "SCENARIO".into(),
        value: s.file.display().to_string(),
        allowed: "needs bottom.kind = \"contact\" and a [contact] table to calibrate".into(),
    })?;
    let z = s
        .string
        .sections()
        .last()
        .map(|sec| sec.impedance_n_s_m())
        .unwrap_or(1.0);
    let tau = s.excitation.pulse_duration_s();
    // 500 steps over the target pulse; simulate 4 pulse lengths.
    let dt = tau / 500.0;
    let steps = 2000;
    let target: Vec<f64> = (0..=steps)
        .map(|n| {
            let t = n as f64 * dt;
            if t <= tau {
                s.excitation.force(t).max(0.0)
            } else {
                0.0
            }
        })
        .collect();
    let (tf, t_first) = features(&target, dt);
    let norm = target.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut buf = Vec::with_capacity(steps + 1);
    let score = |spec: &ContactSpec, buf: &mut Vec<f64>| -> Option<(f64, PulseFeatures, f64)> {
        single_blow(spec, z, dt, steps, buf)?;
        let (sf, first) = features(buf, dt);
        let mut d2 = 0.0;
        for (i, g) in target[t_first..].iter().enumerate() {
            let x = buf.get(first + i).copied().unwrap_or(0.0).max(0.0);
            d2 += (x - g) * (x - g);
        }
        let shape = d2.sqrt() / norm;
        let e = |a: f64, b: f64| (a - b) / b;
        let obj = e(sf.duration_s, tf.duration_s).powi(2)
            + e(sf.peak_n, tf.peak_n).powi(2)
            + e(sf.impulse_n_s, tf.impulse_n_s).powi(2)
            + shape * shape;
        Some((obj, sf, shape))
    };
    let x0 = [
        base.rock.loading_stiffness_n_m.ln(),
        (base.rock.unloading_stiffness_n_m / base.rock.loading_stiffness_n_m - 1.0)
            .max(1e-3)
            .ln(),
        base.piston_bit.stiffness_n_m.ln(),
        base.bit_string.stiffness_n_m.ln(),
    ];
    let mut obj = |p: &[f64; 4]| {
        score(&with_params(&base, p), &mut buf)
            .map(|r| r.0)
            .filter(|v| v.is_finite())
            .unwrap_or(1e6)
    };
    // Coarse scan of k2/k1 first: with much permanent penetration the bit never rebounds
    // back onto the string and every point scores the same (no pulse at all).
    let mut x0 = x0;
    let mut best0 = obj(&x0);
    for r in [1e-3f64, 1e-2, 0.03, 0.1, 0.3, 1.0, 4.0] {
        let mut x = x0;
        x[1] = r.ln();
        let v = obj(&x);
        if v < best0 {
            best0 = v;
            x0 = x;
        }
    }
    let (best, residual, evaluations) = nelder_mead(&mut obj, x0, 0.5, max_evaluations);
    let mut spec = with_params(&base, &best);
    let mut buf = Vec::with_capacity(steps + 1);
    let (_, fitted, shape_error) = score(&spec, &mut buf).unwrap_or_default();
    spec.period_s = base.period_s;
    Ok(Calibration {
        spec,
        target: tf,
        fitted,
        shape_error,
        residual,
        evaluations,
        dt_s: dt,
    })
}

/// The report `dthsim calibrate` prints.
pub fn report(c: &Calibration) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let e = |a: f64, b: f64| 100.0 * (a - b) / b;
    let (t, f) = (&c.target, &c.fitted);
    let _ = writeln!(
        o,
        "calibration of the contact model against the target pulse ({} evaluations, dt = {:.3e} s)",
        c.evaluations, c.dt_s
    );
    let _ = writeln!(o, "  feature      target         fitted         error");
    let _ = writeln!(
        o,
        "  duration     {:.4e} s   {:.4e} s   {:+.2} %",
        t.duration_s,
        f.duration_s,
        e(f.duration_s, t.duration_s)
    );
    let _ = writeln!(
        o,
        "  peak         {:.4e} N   {:.4e} N   {:+.2} %",
        t.peak_n,
        f.peak_n,
        e(f.peak_n, t.peak_n)
    );
    let _ = writeln!(
        o,
        "  impulse      {:.4e} Ns  {:.4e} Ns  {:+.2} %",
        t.impulse_n_s,
        f.impulse_n_s,
        e(f.impulse_n_s, t.impulse_n_s)
    );
    let _ = writeln!(
        o,
        "  shape (relative L2 after aligning starts): {:.2} %",
        100.0 * c.shape_error
    );
    let _ = writeln!(
        o,
        "  residual (sum of squared relative errors): {:.4e}",
        c.residual
    );
    let s = &c.spec;
    let _ = writeln!(o, "fitted parameters (paste into the [contact] tables):");
    let _ = writeln!(
        o,
        "  [contact.rock]        loading_stiffness_n_m = {:.4e}, unloading_stiffness_n_m = {:.4e}",
        s.rock.loading_stiffness_n_m, s.rock.unloading_stiffness_n_m
    );
    let _ = writeln!(
        o,
        "  [contact.piston_bit]  stiffness_n_m = {:.4e}",
        s.piston_bit.stiffness_n_m
    );
    let _ = writeln!(
        o,
        "  [contact.bit_string]  stiffness_n_m = {:.4e}",
        s.bit_string.stiffness_n_m
    );
    o
}
