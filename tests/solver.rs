//! Time-domain solver tests: conservation laws, d'Alembert, convergence orders, dissipation.

use dthsim::modal::FeModes;
use dthsim::model::{DrillString, FeModel, MassMatrix, Mesh, MeshResolution, TopBoundary};
use dthsim::scenario::Damping;
use dthsim::solver::{
    simulate, AlphaParams, FieldFrame, LinearSystem, Observer, ProbeSpec, RunSpec, Sample, Stepper,
    Tri,
};

/// Bar wave speed sqrt(E / rho) = 5122.70 m/s (docs/physics.md §1), computed, not rounded: the
/// Courant-1 test needs dt = h / a exactly.
use dthsim::reference::paper_wave_speed_m_s as wave_speed;

use dthsim::reference::paper_section as rod;

fn fe(l: f64, n: usize, mass: MassMatrix) -> FeModel {
    FeModel::new(
        Mesh::build(&DrillString::uniform(rod(l)), MeshResolution::Elements(n)),
        mass,
        TopBoundary::Free,
    )
}

#[derive(Default)]
struct Memory {
    samples: Vec<Sample>,
    fields: Vec<FieldFrame>,
}

impl Observer for Memory {
    fn sample(&mut self, s: &Sample) -> dthsim::solver::ObserverResult {
        self.samples.push(s.clone());
        Ok(())
    }
    fn field(&mut self, f: &FieldFrame) -> dthsim::solver::ObserverResult {
        self.fields.push(f.clone());
        Ok(())
    }
}

fn spec(method: AlphaParams, dt: f64, duration: f64, damping: Damping) -> RunSpec {
    RunSpec {
        method,
        method_name: "test".into(),
        dt_s: dt,
        duration_s: duration,
        sample_every: 1,
        field_every: 0,
        field_stride: 1,
        dense_from_s: f64::INFINITY,
        probes: vec![],
        damping,
        feed_force_n: 0.0,
    }
}

/// Trapezoidal pulse with corners at multiples of `dt` (so the trapezoidal rule, which the
/// Newmark momentum update applies to the force, integrates it exactly).
fn trapezoid(dt: f64, peak: f64) -> impl Fn(f64) -> f64 + Sync {
    let (t1, t2, t3) = (4.0 * dt, 10.0 * dt, 14.0 * dt);
    move |t: f64| {
        if t <= 0.0 || t >= t3 {
            0.0
        } else if t < t1 {
            peak * t / t1
        } else if t <= t2 {
            peak
        } else {
            peak * (t3 - t) / (t3 - t2)
        }
    }
}

#[test]
fn momentum_equals_impulse_and_energy_balances_for_average_acceleration() {
    let model = fe(50.0, 200, MassMatrix::Consistent);
    let dt = 1e-5;
    let f = trapezoid(dt, 1e5);
    let impulse = 1e5 * (10.0 - 4.0) * dt + 1e5 * 0.5 * (4.0 + 4.0) * dt; // 1.0 N s
    let mut obs = Memory::default();
    let s = spec(AlphaParams::average_acceleration(), dt, 0.02, Damping::None);
    simulate(&model, &s, &f, &mut obs, None).unwrap();
    let last = obs.samples.last().unwrap();
    // Momentum: 1^T M a = F exactly (K 1 = 0), so P is the trapezoidal integral of F:
    // exact here up to rounding of ~2000 additions (~1e-13 relative).
    assert!(
        (last.momentum_n_s - impulse).abs() / impulse < 1e-10,
        "P = {}",
        last.momentum_n_s
    );
    // Rigid-body velocity P / m.
    let m = 7850.0 * 0.0057 * 50.0;
    assert!((last.rigid[1] - impulse / m).abs() / (impulse / m) < 1e-10);
    // Energy: the average acceleration method conserves the discrete energy exactly; the
    // residual is rounding (relative ~ steps * eps ~ 1e-12).
    let scale = obs
        .samples
        .iter()
        .map(|s| s.work_j.abs())
        .fold(0.0, f64::max);
    let worst = obs
        .samples
        .iter()
        .map(|s| s.residual_j.abs())
        .fold(0.0, f64::max);
    assert!(worst / scale < 1e-10, "residual {worst} of {scale}");
    // Kinetic energy splits into rigid + relative, both non-negative.
    assert!(last.kinetic_relative_j > 0.0 && last.kinetic_rigid_j > 0.0);
}

/// d'Alembert for a force `F` on the bottom (x = l) of a free rod, before the first reflection
/// from the top returns: the wave travels up, stress `sigma = F(t - (l - x)/a)/S`; the free top
/// reflects it with the opposite stress sign: `sigma(x,t) = [F(t-(l-x)/a) - F(t-(l+x)/a)]/S`.
fn dalembert_stress(f: &dyn Fn(f64) -> f64, l: f64, x: f64, t: f64) -> f64 {
    dthsim::reference::dalembert_stress(f, l, wave_speed(), 0.0057, x, t)
}

/// Upper bound on the error of a half-sine force pulse (peak `p`, duration `tau`) after it has
/// travelled `dist` through consistent-mass elements of size `h` integrated by average
/// acceleration with step `dt`: `(1/pi) ∫ |F(w)| |exp(i dphi(w)) - 1| dw`, where
/// `|F(w)| = p (pi/tau) |2 cos(w tau / 2)| / |(pi/tau)² - w²|` is the pulse's spectrum and
/// `dphi = (k_d(w) - w/a) dist` the phase error of the discrete wave: the average acceleration
/// method responds at the warped frequency `w' = (2/dt) tan(w dt / 2)`, and consistent mass
/// gives `w'² = (a/h)² 6 (1 - cos(k_d h)) / (2 + cos(k_d h))`. Waves beyond the mesh cutoff
/// count with the full error 2.
fn dispersion_bound(p: f64, tau: f64, dist: f64, h: f64, dt: f64) -> f64 {
    let a = wave_speed();
    let w0 = std::f64::consts::PI / tau;
    let w_max = 200.0 * w0;
    let n = 400_000;
    let dw = w_max / n as f64;
    let mut sum = 0.0;
    for i in 0..n {
        let w = (i as f64 + 0.5) * dw;
        let spec =
            p * w0 * (2.0 * (w * tau / 2.0).cos()).abs() / (w0 * w0 - w * w).abs().max(1e-30);
        let wp = 2.0 / dt * (w * dt / 2.0).tan();
        let r = (wp * h / a).powi(2) / 6.0;
        let c = (1.0 - 2.0 * r) / (1.0 + r);
        let err = if (-1.0..=1.0).contains(&c) && w * dt < std::f64::consts::PI {
            let dphi = (c.acos() / h - w / a) * dist;
            2.0 * (dphi / 2.0).sin().abs()
        } else {
            2.0
        };
        sum += spec.min(p * tau * 2.0) * err * dw;
    }
    // Tail beyond w_max: |F| <= 2 p w0 / w², error <= 2.
    sum += 2.0 * 2.0 * p * w0 / w_max;
    sum / std::f64::consts::PI
}

#[test]
fn half_sine_travels_reflects_and_matches_dalembert() {
    let l = 100.0;
    let n = 2000; // h = 0.05 m
    let model = fe(l, n, MassMatrix::Consistent);
    let h = l / n as f64;
    let dt = h / (wave_speed() * 2f64.sqrt()); // Courant 1/sqrt(2): consistent-mass and AA errors cancel
    let tau = 1e-3;
    let peak = 1e5;
    let f = move |t: f64| dthsim::reference::half_sine(peak, tau, t);
    let mut s = spec(
        AlphaParams::average_acceleration(),
        dt,
        1.6 * l / wave_speed(),
        Damping::None,
    );
    s.probes = vec![
        // Element stress is constant per element: compare at the element's midpoint.
        ProbeSpec {
            name: "mid".into(),
            depth_m: l / 2.0 + 0.5 * h,
        },
        ProbeSpec {
            name: "top".into(),
            depth_m: 0.0,
        },
    ];
    let mut obs = Memory::default();
    simulate(&model, &s, &f, &mut obs, None).unwrap();
    // Stress at mid-rod: the incident wave, then the reflection from the free top with the
    // opposite sign. Tolerance: the dispersion error expected for this mesh and step, from the
    // scheme's own dispersion relation (bound derived below) plus 1e-3 of the peak for the
    // trapezoidal sampling of the force.
    let smax = peak / 0.0057;
    let bound = dispersion_bound(peak, tau, 1.5 * l, h, dt) / 0.0057 + 1e-3 * smax;
    let mut worst: f64 = 0.0;
    for smp in &obs.samples {
        let exact = dalembert_stress(&f, l, l / 2.0 + 0.5 * h, smp.t_s);
        worst = worst.max((smp.probe_stress_pa[0] - exact).abs());
    }
    println!(
        "half-sine: worst mid-rod stress error {:.3e} of peak, dispersion bound {:.3e}",
        worst / smax,
        bound / smax
    );
    assert!(
        bound / smax < 0.05,
        "the bound must be tight enough to mean something"
    );
    assert!(
        worst <= bound,
        "mid-rod stress error {:.3e} > bound {:.3e}",
        worst / smax,
        bound / smax
    );
    // wave_speed()rrival at the top after l / a, and the free end doubles the particle velocity:
    // v(0, t) = 2 F(t - l/a) / Z, Z = rho a S (a reflection with the free-end sign).
    let z = 7850.0 * wave_speed() * 0.0057;
    let arrival = obs
        .samples
        .iter()
        .find(|smp| (smp.probe_v_m_s[1] + smp.rigid[1]).abs() > 0.05 * 2.0 * peak / z)
        .unwrap()
        .t_s;
    assert!(
        (arrival - l / wave_speed()).abs() < 0.1 * tau,
        "arrival {arrival} vs {}",
        l / wave_speed()
    );
    let vmax = obs
        .samples
        .iter()
        .map(|smp| smp.probe_v_m_s[1] + smp.rigid[1])
        .fold(f64::MIN, f64::max);
    assert!(
        (vmax - 2.0 * peak / z).abs() / (2.0 * peak / z) < 2e-3,
        "v_top max {vmax}"
    );
}

#[test]
fn central_difference_at_courant_one_is_dalembert() {
    // Lumped mass + central difference at dt = h / a: the interior update is
    // u_j^{n+1} = u_{j+1}^n + u_{j-1}^n - u_j^{n-1}, which any travelling wave g(t - x/a) sampled
    // at the nodes satisfies exactly. So the stress history of every element is the bottom
    // element's history delayed by a whole number of steps (one per element), to rounding,
    // until the reflection from the free top comes back; after it the free end adds the
    // reflected wave with the opposite stress sign: sigma_e(n) = s_b(n - k1) - s_b(n - k2).
    let l = 40.0;
    let n = 400;
    let model = fe(l, n, MassMatrix::Lumped);
    let h = l / n as f64;
    let dt = h / wave_speed();
    let f = move |t: f64| {
        let tau = 20.0 * dt;
        if t > 0.0 && t < tau {
            1e5 * (std::f64::consts::PI * t / tau).sin()
        } else {
            0.0
        }
    };
    let mut s = spec(
        AlphaParams::central_difference(),
        dt,
        2.5 * l / wave_speed(),
        Damping::None,
    );
    let e_mid = 150; // element 150: midpoint at 15.05 m
    s.probes = vec![
        ProbeSpec {
            name: "mid".into(),
            depth_m: (e_mid as f64 + 0.5) * h,
        },
        ProbeSpec {
            name: "bottom".into(),
            depth_m: l - 0.5 * h,
        },
    ];
    let mut obs = Memory::default();
    simulate(&model, &s, &f, &mut obs, None).unwrap();
    let sb: Vec<f64> = obs.samples.iter().map(|x| x.probe_stress_pa[1]).collect();
    let k1 = n - 1 - e_mid; // steps from the bottom element to element e_mid
    let k2 = n - 1 + e_mid + 1; // up to the top and back down
    let smax = sb.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let mut worst: f64 = 0.0;
    for (step, smp) in obs.samples.iter().enumerate() {
        let d = |k: usize| if step >= k { sb[step - k] } else { 0.0 };
        // Before the top reflection reaches the bottom element again (2n steps), the bottom
        // history is the pure input.
        if step + k1 >= 2 * n || step >= 2 * n {
            break;
        }
        let expect = d(k1) - d(k2);
        worst = worst.max((smp.probe_stress_pa[0] - expect).abs());
    }
    println!(
        "CD at Courant 1: worst deviation from d'Alembert {:.3e} of peak",
        worst / smax
    );
    assert!(smax > 0.5e5 / 0.0057);
    // Rounding: the stress is a difference of nodal displacements that carry the accumulated
    // impulse (~20 pulse steps of increments), over ~800 steps: 800 * 20 * eps = 2e-12.
    assert!(
        worst / smax < 1e-11,
        "CD error {:.3e} of peak",
        worst / smax
    );
}

#[test]
fn average_acceleration_converges_at_order_two_in_dt() {
    let model = fe(20.0, 40, MassMatrix::Consistent);
    let tau = 2e-3;
    let f = move |t: f64| {
        if t > 0.0 && t < tau {
            1e5 * (std::f64::consts::PI * t / tau).sin().powi(2)
        } else {
            0.0
        }
    };
    let t_end = 0.02;
    let bottom = |dt: f64| {
        let mut obs = Memory::default();
        let s = spec(
            AlphaParams::average_acceleration(),
            dt,
            t_end,
            Damping::None,
        );
        simulate(&model, &s, &f, &mut obs, None).unwrap();
        obs.samples.last().unwrap().bottom_u_rel_m
    };
    let dts = [4e-6, 2e-6, 1e-6];
    let u: Vec<f64> = dts.iter().map(|&d| bottom(d)).collect();
    // Richardson: (u1 - u2) / (u2 - u3) = 2^p on the same mesh (spatial error cancels).
    let p = ((u[0] - u[1]) / (u[1] - u[2])).abs().log2();
    println!("observed order in dt: {p:.3}");
    assert!((p - 2.0).abs() < 0.2, "order {p}");
}

#[test]
fn generalized_alpha_damps_the_highest_modes_by_its_spectral_radius() {
    for rho in [0.0, 0.5, 0.8, 1.0] {
        // One undamped mode with omega dt = 1e4 (the high-frequency limit). The amplification
        // matrix A maps (u, dt v, dt² a)_n to step n+1; build it column by column and compare its
        // spectral radius with rho_inf. At finite omega dt the radius deviates from its limit;
        // for rho_inf = 0 the limit is a triple (defective) zero eigenvalue, so the deviation
        // scales as eps^(1/3) with eps = 1/(omega dt)²: bound 2 (omega dt)^(-2/3) = 4.3e-3.
        let w: f64 = 1e6;
        let dt = 1e-2;
        let sys = LinearSystem {
            m: Tri {
                diag: vec![1.0],
                off: vec![],
            },
            c: Tri::zeros(1),
            k: Tri {
                diag: vec![w * w],
                off: vec![],
            },
            b: vec![0.0],
            f_const: vec![0.0],
        };
        let mut stepper = Stepper::new(sys, AlphaParams::generalized_alpha(rho), dt).unwrap();
        let mut amp = nalgebra::Matrix3::<f64>::zeros();
        for col in 0..3 {
            let mut st = stepper.rest(0.0).unwrap();
            st.u[0] = if col == 0 { 1.0 } else { 0.0 };
            st.v[0] = if col == 1 { 1.0 / dt } else { 0.0 };
            st.a[0] = if col == 2 { 1.0 / (dt * dt) } else { 0.0 };
            stepper.step(&mut st, 0.0);
            amp[(0, col)] = st.u[0];
            amp[(1, col)] = st.v[0] * dt;
            amp[(2, col)] = st.a[0] * dt * dt;
        }
        let radius = amp
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        println!("rho_inf = {rho}: spectral radius {radius:.5}");
        let bound = 2.0 * (w * dt).powf(-2.0 / 3.0);
        assert!((radius - rho).abs() < bound, "rho {rho}: {radius}");
    }
}

#[test]
fn constant_modal_damping_decays_every_mode_at_zeta_omega() {
    let l = 10.0;
    let zeta = 0.01;
    let model = fe(l, 60, MassMatrix::Consistent);
    let modes = FeModes::compute(&model, 61).unwrap();
    let dt = 2e-6;
    let tau = 5e-5;
    let f = move |t: f64| {
        if t > 0.0 && t < tau {
            1e5 * (std::f64::consts::PI * t / tau).sin()
        } else {
            0.0
        }
    };
    let mut s = spec(
        AlphaParams::average_acceleration(),
        dt,
        0.08,
        Damping::Modal { ratio: zeta },
    );
    s.field_every = 5;
    s.sample_every = 5;
    let mut obs = Memory::default();
    simulate(&model, &s, &f, &mut obs, None).unwrap();
    let m = Tri::from_csr(model.mass());
    let phi = modes.shapes();
    let nn = phi.nrows();
    let mut mu = vec![0.0; nn];
    let mut mv = vec![0.0; nn];
    for i in 1..=6 {
        let w = modes.omega_rad_s()[i];
        // Modal energy E_i = (q'^2 + w^2 q^2)/2 decays as exp(-2 zeta w t), up to an O(zeta)
        // ripple; a least-squares slope over many periods recovers 2 zeta w to well under 1 %.
        let (mut xs, mut ys) = (vec![], vec![]);
        for fr in obs.fields.iter().filter(|fr| fr.t_s > 2.0 * tau) {
            m.mul_into(&fr.u_rel_m, &mut mu);
            m.mul_into(&fr.v_rel_m_s, &mut mv);
            let q: f64 = (0..nn).map(|r| phi[(r, i)] * mu[r]).sum();
            let qd: f64 = (0..nn).map(|r| phi[(r, i)] * mv[r]).sum();
            xs.push(fr.t_s);
            ys.push((0.5 * (qd * qd + w * w * q * q)).ln());
        }
        let n = xs.len() as f64;
        let (xm, ym) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
        let slope = xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| (x - xm) * (y - ym))
            .sum::<f64>()
            / xs.iter().map(|x| (x - xm).powi(2)).sum::<f64>();
        let rate = -slope / 2.0;
        let rel = (rate - zeta * w) / (zeta * w);
        println!(
            "mode {i}: decay rate {rate:.3} 1/s vs zeta omega = {:.3} ({rel:+.2e})",
            zeta * w
        );
        assert!(rel.abs() < 0.02, "mode {i}: {rel}");
    }
}

/// A bottom load returning a given force: runs the general (unfused) path of the step.
struct Given(f64);

impl dthsim::solver::BottomLoad for Given {
    fn solve(&mut self, _t: f64, _u0: f64, _gu: f64, _v0: f64, _gv: f64) -> Result<f64, String> {
        Ok(self.0)
    }
}

#[test]
fn fused_kernels_equal_the_general_path() {
    // The fused physical Newmark kernel and the one-pass explicit kernel compute the same step
    // as the general path with the additions in another order: after 500 steps the states agree
    // to 500 steps * ~10 operations * 2 eps * (condition of S < 2) ~ 4e-12 relative.
    for (mass, p, damping) in [
        (
            MassMatrix::Consistent,
            AlphaParams::average_acceleration(),
            (0.5, 2e-6),
        ),
        (
            MassMatrix::Mixed,
            AlphaParams::newmark(1.0 / 6.0, 0.5),
            (0.0, 1e-6),
        ),
        (
            MassMatrix::Lumped,
            AlphaParams::central_difference(),
            (3.0, 0.0),
        ),
    ] {
        let model = fe(30.0, 300, mass);
        let m = Tri::from_csr(model.mass());
        let k = Tri::from_csr(model.stiffness());
        let mut b = vec![0.0; model.dof_count()];
        b[model.bottom_dof()] = 1.0;
        let sys = LinearSystem {
            c: Tri::combine(damping.0, &m, damping.1, &k),
            m,
            k,
            b,
            f_const: vec![0.0; model.dof_count()],
        };
        let dt = 0.9 * (30.0 / 300.0) / wave_speed() / 2.0;
        let mut fused = Stepper::new(sys.clone(), p, dt).unwrap();
        let mut general = Stepper::new(sys, p, dt).unwrap();
        let mut s1 = fused.rest(0.0).unwrap();
        let mut s2 = general.rest(0.0).unwrap();
        for step in 1..=500 {
            let f = if step < 40 {
                1e5 * (step as f64 / 40.0 * std::f64::consts::PI).sin()
            } else {
                0.0
            };
            fused.step(&mut s1, f);
            general.step_coupled(&mut s2, &mut Given(f)).unwrap();
        }
        let scale = s1.u.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let err =
            s1.u.iter()
                .zip(&s2.u)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(err <= 1e-11 * scale, "{mass:?}: {err:e} of {scale:e}");
        assert!(
            (s1.work - s2.work).abs() <= 1e-11 * s1.work.abs(),
            "{mass:?}: work"
        );
        assert!(
            (s1.dissipated - s2.dissipated).abs() <= 1e-11 * s1.work.abs(),
            "{mass:?}: dissipated"
        );
    }
}
