//! The stress envelope exact to the step (issue 18 item 3, `dthsim run --exact-envelope`).
//!
//! (a) The every-step envelope equals the max / min taken here, independently, over field
//!     snapshots at *every* step (`field_every = 1`, every node: `field_stride = 1`), in the
//!     three ways the engine takes it: modal coordinates by the transform (the paper's 60 m
//!     case, constant modal damping), physical coordinates (the same string undamped), and
//!     modal stress rows at the field nodes (the two-section string). Both runs integrate
//!     the same recurrence bit for bit (in modal coordinates both jump one step at a time) and
//!     evaluate the same nodal stress with the same arithmetic, except on the transform path:
//!     a snapshot's transform carries the velocities in its imaginary part, the every-step
//!     envelope the next step's displacements. Tolerances: 1e-12 of the run's largest
//!     |stress| (physical, rows: the same bits are expected, 0 is measured); on the transform
//!     path the snapshot's own rounding: the DCT snapshots differ from the rows path by up to
//!     1.35e-10 of the largest stress (BENCHMARKS.md, "Field snapshots: one Bluestein DCT-I"),
//!     so 1.35e-10. (Measured ~2e-11; the every-step value agrees with a transform of zero
//!     imaginary part to 5e-15 of the peak, and with an `O(N²)` cosine sum to the unit test's
//!     bound in `solver::envelope`, so the gap is the snapshot's velocity part's rounding.)
//!     The times of the extrema are checked by reading the snapshot run's stress at them.
//! (b) It is >= the default envelope (over the field snapshots) at every field node (less the
//!     snapshots' rounding, 1.35e-10 of the peak as in (a)), and
//!     beats it somewhere by more than 1 % of the peak (so the test fails if the flag fell
//!     back to the snapshots).
//! (c) At probes placed on nodes, its max tension and compression equal the largest of the
//!     per-blow `/extrema` (`--exact-extrema`). Tolerance: the extrema tracker integrates with
//!     the modal engine's jumps and refines from the probe's stress row; the modal and the
//!     physical formulation agree to 1.4e-11 of the peak (`tests/modal_engine.rs`), the
//!     widest gap between two of the engine's arithmetic paths: 2e-11 of the peak.

use std::path::PathBuf;
use std::process::Command;

use dthsim::case::{Case, RunSettings};
use dthsim::scenario::Scenario;
use dthsim::solver::{EnvelopeRecord, FieldFrame, Observer, ObserverResult, Sample};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn dir() -> PathBuf {
    common::temp_dir("envelope-exact")
}

fn scenario_text(file: &str) -> String {
    std::fs::read_to_string(root().join("scenarios").join(file)).unwrap()
}

/// Collects the every-step envelope (`exact`) or, from the field frames, the max / min per
/// field node, and the stress at given (step, node) pairs.
#[derive(Default)]
struct Collect {
    exact: bool,
    envelope: Option<EnvelopeRecord>,
    node_index: Vec<usize>,
    hi: Vec<(f64, f64)>,
    lo: Vec<(f64, f64)>,
    frames: u64,
    /// (time, node position in the frame) to read, and the values read.
    wanted: Vec<(f64, usize)>,
    read: Vec<Option<f64>>,
}

impl Observer for Collect {
    fn sample(&mut self, _s: &Sample) -> ObserverResult {
        Ok(())
    }
    fn field(&mut self, f: &FieldFrame) -> ObserverResult {
        if self.exact {
            return Ok(());
        }
        if self.frames == 0 {
            self.node_index = f.node_index.clone();
            let n = f.stress_pa.len();
            self.hi = vec![(f64::NEG_INFINITY, 0.0); n];
            self.lo = vec![(f64::INFINITY, 0.0); n];
            self.read = vec![None; self.wanted.len()];
        }
        self.frames += 1;
        for (j, &s) in f.stress_pa.iter().enumerate() {
            if s > self.hi[j].0 {
                self.hi[j] = (s, f.t_s);
            }
            if s < self.lo[j].0 {
                self.lo[j] = (s, f.t_s);
            }
        }
        for (k, &(t, j)) in self.wanted.iter().enumerate() {
            if (t - f.t_s).abs() < 1e-12 {
                self.read[k] = Some(f.stress_pa[j]);
            }
        }
        Ok(())
    }
    fn wants_envelope(&self) -> bool {
        self.exact
    }
    fn envelope_every_step(&self) -> bool {
        self.exact
    }
    fn envelope(&mut self, e: &EnvelopeRecord) -> ObserverResult {
        self.envelope = Some(e.clone());
        Ok(())
    }
}

/// Runs `text` for `duration_s` both ways (field nodes every `stride` nodes) and checks (a);
/// returns the worst deviation relative to the peak.
fn every_step_equals_snapshots(
    name: &str,
    text: &str,
    duration_s: f64,
    stride: usize,
    rel_tol: f64,
) -> f64 {
    let path = dir().join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let case = Case::from_scenario(&Scenario::load(&path).unwrap()).unwrap();
    let settings = |field_every: u64| RunSettings {
        duration_s,
        sample_every: case.sample_every(None),
        field_every,
        dense_from_s: f64::INFINITY,
        field_stride: stride,
    };
    let mut b = Collect {
        exact: true,
        ..Default::default()
    };
    let sb = case
        .simulate(&case.run_spec(&settings(case.field_every())), &mut b, None)
        .unwrap();
    let env = b.envelope.expect("an every-step envelope");
    assert!(env.every_step, "{name}");
    assert_eq!(
        env.steps,
        sb.steps + 1,
        "{name}: every step and the initial state"
    );
    // the snapshot run reads its stress at the envelope's times, at the envelope's nodes
    let nn = case.model.mesh().node_count();
    let fnodes = dthsim::solver::field_nodes(nn, stride);
    let pos = |i: usize| fnodes.iter().position(|&n| n == i).unwrap();
    let mut a = Collect::default();
    for (k, &i) in env.node_index.iter().enumerate() {
        a.wanted.push((env.t_max_tension_s[k], pos(i)));
        a.wanted.push((env.t_max_compression_s[k], pos(i)));
    }
    let sa = case
        .simulate(&case.run_spec(&settings(1)), &mut a, None)
        .unwrap();
    assert_eq!(sa.formulation, sb.formulation, "{name}");
    assert_eq!(a.frames, sa.steps + 1, "{name}: a snapshot at every step");
    let peak =
        a.hi.iter()
            .zip(&a.lo)
            .map(|(h, l)| h.0.abs().max(l.0.abs()))
            .fold(0.0f64, f64::max);
    assert!(peak > 1e6, "{name}: peak {peak}");
    let tol = rel_tol * peak;
    let mut worst: f64 = 0.0;
    for (k, &i) in env.node_index.iter().enumerate() {
        let j = pos(i);
        let d_hi = (env.max_tension_pa[k] - a.hi[j].0).abs();
        let d_lo = (env.max_compression_pa[k] + a.lo[j].0).abs();
        // the snapshot run's stress at the envelope's times is the extremum
        let at_hi = a.read[2 * k].expect("a snapshot at the time of the max");
        let at_lo = a.read[2 * k + 1].expect("a snapshot at the time of the min");
        let d_t = (at_hi - env.max_tension_pa[k])
            .abs()
            .max((at_lo + env.max_compression_pa[k]).abs());
        worst = worst.max(d_hi).max(d_lo).max(d_t);
        assert!(
            d_hi <= tol && d_lo <= tol && d_t <= tol,
            "{name}: node {i}: max {} vs {}, min {} vs {}, at the times {at_hi} {at_lo}",
            env.max_tension_pa[k],
            a.hi[j].0,
            -env.max_compression_pa[k],
            a.lo[j].0
        );
    }
    println!(
        "{name} ({} formulation, {} nodes, {} steps): every-step envelope vs every-step snapshots: worst {:.3e} of the peak {:.3} MPa (tolerance {rel_tol:e})",
        sb.formulation,
        env.node_index.len(),
        sb.steps,
        worst / peak,
        peak / 1e6
    );
    assert!(!env.node_index.is_empty());
    worst / peak
}

#[test]
fn every_step_envelope_equals_snapshots_at_every_step() {
    let paper = scenario_text("paper-l4-60m.toml");
    // modal coordinates (constant modal damping), every node by the transform
    every_step_equals_snapshots("modal-60m", &paper, 0.06, 1, 1.35e-10);
    // physical coordinates: the same string without damping
    let undamped = paper.replace(
        "[damping]\nkind = \"modal\"\nratio = 0.001",
        "[damping]\nkind = \"none\"",
    );
    assert_ne!(undamped, paper);
    every_step_equals_snapshots("physical-60m", &undamped, 0.06, 1, 1e-12);
    // modal stress rows at the field nodes (not a uniform chain)
    every_step_equals_snapshots(
        "rows-two-section",
        &scenario_text("two-section-body.toml"),
        0.02,
        8,
        1e-12,
    );
}

mod common;
use common::{json_array as arr, json_messages as messages};

fn run(scenario: &std::path::Path, out: &std::path::Path, flag: &str) -> String {
    let r = Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--duration",
            "0.06",
            flag,
            "-o",
        ])
        .arg(out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    String::from_utf8_lossy(&r.stdout).into_owned()
}

#[test]
fn exact_envelope_bounds_the_snapshots_and_matches_the_extrema() {
    let d = dir();
    let text = scenario_text("paper-l4-60m.toml");
    let plain = d.join("plain.toml");
    std::fs::write(&plain, &text).unwrap();
    let case = Case::from_scenario(&Scenario::load(&plain).unwrap()).unwrap();
    let nodes = case.model.mesh().nodes_m().to_vec();
    let n = nodes.len();
    // probes on nodes: the ends and two interior nodes
    let on: Vec<usize> = vec![0, n / 3, n / 2 + 7, n - 1];
    let mut probes = String::from("\n[output]\n");
    for &i in &on {
        probes.push_str(&format!(
            "[[output.probes]]\nname = \"n{i}\"\ndepth_m = {:?}\n",
            nodes[i]
        ));
    }
    let scenario = d.join("probes.toml");
    std::fs::write(&scenario, format!("{text}{probes}")).unwrap();
    let (snap, exact) = (d.join("snap.mcap"), d.join("exact.mcap"));
    let line_snap = run(&scenario, &snap, "--exact-extrema");
    let line_exact = run(&scenario, &exact, "--exact-envelope");
    assert!(
        line_snap.contains("envelope over ") && line_snap.contains("field snapshots"),
        "{line_snap}"
    );
    assert!(
        line_exact.contains("envelope over every step"),
        "{line_exact}"
    );
    let (bs, be) = (
        std::fs::read(&snap).unwrap(),
        std::fs::read(&exact).unwrap(),
    );
    let (es, ee) = (
        &messages(&bs, "/envelope")[0],
        &messages(&be, "/envelope")[0],
    );
    assert_eq!(es["every_step"].as_f64(), Some(0.0));
    assert_eq!(ee["every_step"].as_f64(), Some(1.0));
    assert_eq!(es["steps"].as_f64(), es["snapshots"].as_f64());
    let de = arr(ee, "depth_m");
    assert_eq!(de, nodes, "every node");
    let (te, ce) = (arr(ee, "max_tension_pa"), arr(ee, "max_compression_pa"));
    let peak = te.iter().chain(&ce).fold(0.0f64, |m, &x| m.max(x.abs()));
    // (b) >= the snapshot envelope at every field node, and above it somewhere
    let (ds, ts, cs) = (
        arr(es, "depth_m"),
        arr(es, "max_tension_pa"),
        arr(es, "max_compression_pa"),
    );
    // the snapshots' own rounding (as in (a)): 1.35e-10 of the peak
    let tol_b = 1.35e-10 * peak;
    let mut gain: f64 = 0.0;
    for (k, x) in ds.iter().enumerate() {
        let i = de
            .iter()
            .position(|d| d == x)
            .expect("a field node is a node");
        assert!(
            te[i] >= ts[k] - tol_b,
            "tension at {x} m: {} < {}",
            te[i],
            ts[k]
        );
        assert!(
            ce[i] >= cs[k] - tol_b,
            "compression at {x} m: {} < {}",
            ce[i],
            cs[k]
        );
        gain = gain.max(te[i] - ts[k]).max(ce[i] - cs[k]);
    }
    println!(
        "every-step envelope above the snapshot envelope by up to {:.3} MPa ({:.1} % of the peak {:.3} MPa)",
        gain / 1e6,
        100.0 * gain / peak,
        peak / 1e6
    );
    assert!(gain > 0.01 * peak, "{gain} of {peak}");
    // (c) at the probes: the largest of the per-blow extrema
    let extrema = messages(&bs, "/extrema");
    assert_eq!(extrema.len(), 2, "0.06 s at T = 0.05 s: two blow periods");
    let tol_c = 2e-11 * peak;
    let mut worst: f64 = 0.0;
    for (p, &i) in on.iter().enumerate() {
        let hi = extrema
            .iter()
            .map(|e| arr(e, "max_stress_pa")[p])
            .fold(f64::NEG_INFINITY, f64::max);
        let lo = extrema
            .iter()
            .map(|e| arr(e, "min_stress_pa")[p])
            .fold(f64::INFINITY, f64::min);
        let d = (te[i] - hi).abs().max((ce[i] + lo).abs());
        worst = worst.max(d);
        assert!(
            d <= tol_c,
            "probe at node {i}: envelope {} / {} vs extrema {hi} / {lo}",
            te[i],
            -ce[i]
        );
    }
    println!(
        "probes on nodes: envelope vs per-blow extrema worst {:.3e} of the peak (tolerance 2e-11)",
        worst / peak
    );
    // the plot says which
    let svg = d.join("exact.svg");
    let r = Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .args(["envelope", exact.to_str().unwrap(), "-o"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let line = String::from_utf8_lossy(&r.stdout);
    assert!(line.contains("over every step"), "{line}");
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.contains("over every step"));
}

/// The estimate `run` checks before the loop counts `--exact-envelope`'s cost: 100 s of the
/// main job with it is estimated above the 1 h soft limit (1.4 h at 90 ns per DOF-step, the
/// measured 83 ns rounded up) and refused without `--yes`, naming the estimate; without the flag the
/// same run is estimated at about a minute (not started here: `--duration` is checked first).
#[test]
fn estimate_counts_the_exact_envelope() {
    let out = dir().join("est-refused.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .args(["run", "scenarios/paper-l1-128m.toml", "--exact-envelope"])
        .args(["--duration", "100", "-o", out.to_str().unwrap()])
        .current_dir(root())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "not refused: {err}");
    assert!(
        err.contains("the estimated wall time") && err.contains("is above 1.0 h"),
        "{err}"
    );
    assert!(!out.exists(), "a refused run wrote {}", out.display());
}
