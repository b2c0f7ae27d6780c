//! The exact per-blow extrema's share of the run (issue 17: "cost <= 10 % of the run"),
//! measured in alternating pairs in one process: the same run as `benches/extrema.rs` (the
//! main job's case, `scenarios/paper-l1-128m.toml`, 2 s simulated through the case layer, no
//! MCAP writing), once with the tracker and once without, the order swapped from one pair to
//! the next. Criterion measures each variant's samples in one block, so a change in the
//! machine's load between the blocks goes into its ratio; here both runs of a pair see about
//! the same load. Prints each pair's ratio (with / without, the process's CPU time, user and
//! system), their median and quartiles, the ratio of the medians and of the fastest runs.
//!
//! Run: `cargo bench --bench extrema_pairs -- --pairs 21` (default 15 pairs, 1-1000).

use std::hint::black_box;
use std::path::PathBuf;

use dthsim::case::{Case, RunSettings};
use dthsim::scenario::Scenario;
use dthsim::solver::{ExtremaRecord, FieldFrame, Observer, ObserverResult, Sample};

/// Simulated duration, s: 40 blows of the 20 Hz train (as `benches/extrema.rs`).
const DURATION_S: f64 = 2.0;

/// Reads what the run hands out and drops it; asks for the per-blow extrema when `period`.
struct Sink {
    period: Option<f64>,
}

impl Observer for Sink {
    fn sample(&mut self, s: &Sample) -> ObserverResult {
        black_box(s.probe_stress_pa.first());
        Ok(())
    }
    fn field(&mut self, f: &FieldFrame) -> ObserverResult {
        black_box(f);
        Ok(())
    }
    fn extrema_period_s(&self) -> Option<f64> {
        self.period
    }
    fn extrema(&mut self, e: &ExtremaRecord) -> ObserverResult {
        black_box(e.max_stress_pa.first());
        Ok(())
    }
}

/// CPU time of the process so far (user + system), s.
fn cpu_s() -> f64 {
    // SAFETY: getrusage writes the struct it is given and nothing else.
    let mut r: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `r` is a valid rusage to write.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut r) };
    assert_eq!(rc, 0, "getrusage failed");
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(r.ru_utime) + t(r.ru_stime)
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let pairs = match args.iter().position(|a| a == "--pairs") {
        Some(i) => match args.get(i + 1).and_then(|s| s.parse::<usize>().ok()) {
            Some(n) if (1..=1000).contains(&n) => n,
            _ => {
                eprintln!("error: --pairs needs an integer from 1 to 1000");
                std::process::exit(2);
            }
        },
        None => 15,
    };
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-l1-128m.toml");
    let scenario = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let case = Case::from_scenario(&scenario).unwrap_or_else(|e| panic!("{e}"));
    let period = case.period_s();
    assert!(period.is_some(), "the main job is periodic");
    let spec = case.run_spec(&RunSettings {
        duration_s: DURATION_S,
        sample_every: case.sample_every(None),
        field_every: case.field_every(),
        dense_from_s: f64::INFINITY,
        field_stride: 1,
    });
    let run = |period: Option<f64>| -> f64 {
        let t0 = cpu_s();
        let mut sink = Sink { period };
        match case.simulate(&spec, &mut sink, None) {
            Ok(st) => black_box(st.extrema_refined_steps),
            Err(e) => panic!("{e}"),
        };
        cpu_s() - t0
    };
    // Warm-up: one run of each.
    run(period);
    run(None);
    let (mut with, mut without, mut ratio) = (vec![], vec![], vec![]);
    for i in 0..pairs {
        let (w, wo) = if i % 2 == 0 {
            let wo = run(None);
            (run(period), wo)
        } else {
            let w = run(period);
            (w, run(None))
        };
        println!(
            "pair {:2}: without {wo:.3} s, with {w:.3} s, ratio {:.4}",
            i + 1,
            w / wo
        );
        with.push(w);
        without.push(wo);
        ratio.push(w / wo);
    }
    for v in [&mut with, &mut without, &mut ratio] {
        v.sort_by(f64::total_cmp);
    }
    println!(
        "{pairs} pairs, 2 s simulated, CPU time: without median {:.3} s (fastest {:.3}), with median {:.3} s (fastest {:.3})",
        quantile(&without, 0.5),
        without[0],
        quantile(&with, 0.5),
        with[0]
    );
    println!(
        "tracker's share: per-pair ratio median {:.4} [quartiles {:.4}-{:.4}], ratio of medians {:.4}, ratio of the fastest runs {:.4}",
        quantile(&ratio, 0.5),
        quantile(&ratio, 0.25),
        quantile(&ratio, 0.75),
        quantile(&with, 0.5) / quantile(&without, 0.5),
        with[0] / without[0]
    );
}

/// As the `dthsim` binary: wide blocks aligned to a cache line (`dthsim::alloc`).
#[global_allocator]
static ALLOC: dthsim::alloc::LineAligned = dthsim::alloc::LineAligned;
