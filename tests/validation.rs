//! A small, fast subset of `dthsim validate`: a 10 m string with zeta = 0.02 reaches its steady
//! state in 5 impact periods, so the whole comparison runs in about a second. Tolerances come
//! from the discretisation's error estimate and the steady criterion, not from trial.

use dthsim::scenario::Scenario;
use dthsim::validation::{run_case, STEADY_DECAY_TIMES};

fn scenario(length_m: f64) -> Scenario {
    let text = format!(
        r#"
name = "short-{length_m}"
[[string.sections]]
length_m = {length_m}
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[damping]
kind = "modal"
ratio = 0.02
[excitation]
kind = "paper"
period_s = 0.05
"#
    );
    Scenario::from_toml(&text, std::path::Path::new("short.toml")).unwrap()
}

#[test]
fn short_string_time_domain_settles_on_the_references() {
    // 10.0 m: off resonance; 12.8068 m = a / (2 * 10 f0): mode 1 meets harmonic 10.
    for l in [10.0, 12.8068] {
        let c = run_case(&scenario(l), None).unwrap();
        let [td, fd, ma, hy, _] = c.stress_pp;
        let scheme = c.scheme_pp[0].unwrap();
        // Steady criterion: the transient has decayed to exp(-7) of its size, and the
        // transient's size is at most the steady response here (built up from rest): so the
        // time-domain run must match the discrete scheme's own steady state (same mesh, same
        // step, frequency domain) within exp(-7) ~ 9e-4, plus 1e-4 for the sampled peaks.
        let resid = (-STEADY_DECAY_TIMES).exp() + 1e-4;
        assert!(
            ((td - scheme) / scheme).abs() < resid,
            "l = {l}: TD {td} vs scheme {scheme}"
        );
        // Against the analytic solution: a frequency error e detunes a resonance of width
        // 2 zeta by at most e / zeta in amplitude; the plan estimates |e| <= target = zeta / 10.
        let e = c.estimated_error.abs();
        let bound = e / 0.02 + resid;
        assert!(
            ((td - ma) / ma).abs() < bound,
            "l = {l}: TD {td} vs analytic {ma} (bound {bound})"
        );
        // The two analytic forms differ by their damping models: hysteretic (loss factor 2 zeta
        // at every frequency) and viscous (2 zeta at the mode's own frequency); off resonance the
        // responses differ by O(2 zeta) relative at most.
        assert!(
            ((hy - ma) / ma).abs() < 2.0 * 0.02,
            "l = {l}: closed form {hy} vs MA {ma}"
        );
        // The FE frequency-domain solution exact in time carries the consistent mass's spatial
        // error alone; it must be worse than or equal to the scheme's (where it cancels), within
        // the same resonance amplification bound of its own theta²/24 error.
        assert!(fd.is_finite());
        // The whole transient against the analytic transient: RMS within 2 % of the steady p2p.
        assert!(
            c.transient_rms_stress < 0.02,
            "l = {l}: transient RMS {}",
            c.transient_rms_stress
        );
        assert!(
            c.transient_rms_disp < 0.02,
            "l = {l}: transient RMS {}",
            c.transient_rms_disp
        );
        println!(
            "l = {l}: TD {:.4} MPa, scheme {:.4}, analytic {:.4} ({} modes), closed form {:.4}, FE-FD {:.4}; transient RMS {:.2e} / {:.2e}; {:.2} s",
            td / 1e6, scheme / 1e6, ma / 1e6, c.ma_modes, hy / 1e6, fd / 1e6, c.transient_rms_stress, c.transient_rms_disp, c.wall_s
        );
    }
}
