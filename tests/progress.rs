//! The terminal display of `dthsim run` when stderr is not a terminal (issue 19, item 3): the
//! setup stages with their sizes, in order, then plain progress lines at every tenth of the
//! simulated time, with a rate in simulated milliseconds per wall second taken from the loop
//! itself and an ETA.

mod common;

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dthsim"))
}

/// The number after `key` in `line` (`key` ends just before it).
fn number_after(line: &str, key: &str) -> Option<f64> {
    let rest = &line[line.find(key)? + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

#[test]
fn plain_lines_when_stderr_is_not_a_terminal() {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = common::temp_dir("progress");
    let out = dir.join("p.mcap");
    // A contact run with a loop of about a second here (with the contact jumps 0.1 s runs in
    // under 0.1 s, too short to measure a rate: the ETA would still read "measuring").
    let o = bin()
        .args([
            "run",
            &format!("{root}/scenarios/contact-granite-4in.toml"),
            "--duration",
            "1.0",
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stderr}");

    // --- the setup stages, in order, with their sizes ---
    let stages: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("setup ["))
        .collect();
    let expect = [
        ("scenario \"", " steps"),
        ("model: ", " DOF"),
        ("modal basis: ", "modes"),
        ("done; the time loop runs", ""),
    ];
    assert_eq!(stages.len(), expect.len(), "{stderr}");
    for (line, (what, size)) in stages.iter().zip(expect) {
        assert!(line.contains(what) && line.contains(size), "{line}");
    }
    let model = stages[1];
    let dofs = number_after(model, "nodes, ").unwrap();
    assert!(
        stdout.contains(&format!("x {dofs} DOF")),
        "{model}\n{stdout}"
    );

    // --- the progress lines: every tenth, in order, ending at 100 % ---
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("progress: "))
        .collect();
    let pct: Vec<f64> = lines
        .iter()
        .map(|l| number_after(l, "progress: ").unwrap())
        .collect();
    assert!(pct.windows(2).all(|w| w[0] <= w[1]), "{pct:?}");
    for tenth in 1..=10 {
        let p = 10.0 * f64::from(tenth);
        // a line at this tenth (printed when the simulated time first reaches it: the sample
        // cadence is 1/1000 of the run, so within 1 %)
        assert!(
            pct.iter().any(|&x| x >= p && x <= p + 1.0),
            "no line at {p} %: {pct:?}"
        );
    }
    assert_eq!(pct.last().copied(), Some(100.0), "{stderr}");

    // --- the rate is the loop's own: the last line's rate (measured from the settled
    // reference to the end) against the summary's simulated time / loop time. The two spans
    // differ by the settling window (2 % of the simulated time here) and the reference's
    // clock reads, so they agree to a few per cent; 15 % leaves room for a loaded machine.
    let last = lines.last().unwrap();
    let rate = number_after(last, "), loop ").and(number_after(
        last.split(", ")
            .find(|p| p.contains("ms simulated per wall s"))
            .unwrap(),
        "",
    ));
    let rate_ms_per_s = rate.expect(last);
    let summary_loop = number_after(&stdout, "loop ").expect(&stdout);
    let simulated = number_after(&stdout, "simulated ").expect(&stdout);
    let overall = 1e3 * simulated / summary_loop;
    assert!(
        (rate_ms_per_s / overall - 1.0).abs() < 0.15,
        "progress rate {rate_ms_per_s} ms/s, summary {simulated} s / {summary_loop} s = {overall} ms/s\n{stderr}"
    );
    // the ETA at the last line is zero, and every measured line has one
    assert!(last.ends_with("ETA 0.0 s"), "{last}");
    for l in &lines {
        assert!(
            l.contains("ms simulated per wall s, ETA ") || l.contains("rate and ETA: measuring"),
            "{l}"
        );
        assert!(!l.contains("sim-ms/s"), "{l}");
    }
}

/// The setup lines the README shows ("## Terminal output") are those of the command it names,
/// but for the wall-clock times in brackets.
#[test]
fn readme_setup_excerpt_is_what_run_prints() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = common::scratch_root().join(format!(
        "dthsim-progress-readme-{}.mcap",
        std::process::id()
    ));
    let o = bin()
        .current_dir(root)
        .args([
            "run",
            "scenarios/paper-l4-60m.toml",
            "--duration",
            "0.2",
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    let untimed = |l: &str| -> Option<String> {
        let rest = l.strip_prefix("setup [")?;
        Some(rest[rest.find("]: ")? + 3..].to_string())
    };
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let shown: Vec<String> = readme.lines().filter_map(untimed).collect();
    let printed: Vec<String> = stderr.lines().filter_map(untimed).collect();
    assert_eq!(shown.len(), 4, "README setup lines: {shown:?}");
    assert_eq!(
        shown, printed,
        "README.md (## Terminal output) differs from what run prints"
    );
    // and its estimate line, up to the machine-dependent wall time
    let cut = |l: &str| l.split(" wall time ~").next().map(str::to_string);
    let shown = readme
        .lines()
        .find(|l| l.starts_with("estimate for "))
        .and_then(cut);
    let printed = stderr
        .lines()
        .find(|l| l.starts_with("estimate for "))
        .and_then(cut);
    assert!(shown.is_some());
    assert_eq!(shown, printed);
}
