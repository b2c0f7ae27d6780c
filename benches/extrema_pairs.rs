//! The exact per-blow extrema's share of the run (issue 17: "cost <= 10 % of the run"),
//! measured in alternating pairs in one process: the same run as `benches/extrema.rs` (the
//! main job's case for 2 s, no MCAP writing; `common/extrema_case.rs`), once with the tracker
//! and once without, the order swapped from one pair to the next. Criterion measures each
//! variant's samples in one block, so a change in the machine's load between the blocks goes
//! into its ratio; here both runs of a pair see about the same load. Prints each pair's ratio
//! (with / without, the process's CPU time, user and system), their median and quartiles, the
//! ratio of the medians and of the fastest runs.
//!
//! Run: `cargo bench --bench extrema_pairs -- --pairs 21` (default 15 pairs, 1-1000).

#[path = "common/extrema_case.rs"]
mod extrema_case;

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
    let (case, spec, period) = extrema_case::main_job();
    let period = Some(period);
    let run = |period: Option<f64>| -> f64 {
        let t0 = cpu_s();
        extrema_case::run(&case, &spec, period);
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
        "{pairs} pairs, {} s simulated, CPU time: without median {:.3} s (fastest {:.3}), with median {:.3} s (fastest {:.3})",
        extrema_case::DURATION_S,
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
