//! Robustness II (issue 15): one table row per defect: the reproduction, the exit code, the
//! message, and that no file was created or overwritten (the case's folder is compared byte
//! for byte before and after, symbolic links included). Runs the real binary in a fresh folder
//! per case.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A small, fast scenario (20 m, 40 elements, physical formulation).
const BASE: &str = r#"name = "robust2"
[[string.sections]]
length_m = 20.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 40
[damping]
kind = "rayleigh"
alpha_per_s = 1.0
beta_s = 1e-6
[integration]
dt_s = 2e-5
[output]
sample_rate_hz = 1000.0
field_rate_hz = 10.0
"#;

mod common;
use common::bin;

fn case_dir(name: &str) -> PathBuf {
    let d = common::scratch_root()
        .join(format!("dthsim-robustness2-{}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every entry under `dir` (recursively): regular files by content, links by target.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let m = p.symlink_metadata().unwrap();
            let key = p.strip_prefix(dir).unwrap().to_path_buf();
            if m.file_type().is_symlink() {
                let t = std::fs::read_link(&p).unwrap();
                out.insert(key, format!("-> {}", t.display()).into_bytes());
            } else if m.is_dir() {
                out.insert(key, b"(dir)".to_vec());
                stack.push(p);
            } else {
                out.insert(key, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// One reproduction of issue 15.
struct Row {
    name: &'static str,
    /// Files to create first: `(name, content)`; content `"->TARGET"` makes a symbolic link.
    files: Vec<(&'static str, String)>,
    args: Vec<&'static str>,
    code: i32,
    /// Fragments of the one-line error.
    want: Vec<&'static str>,
}

fn row(
    name: &'static str,
    files: Vec<(&'static str, String)>,
    args: Vec<&'static str>,
    code: i32,
    want: Vec<&'static str>,
) -> Row {
    Row {
        name,
        files,
        args,
        code,
        want,
    }
}

fn sc() -> (&'static str, String) {
    ("sc.toml", BASE.to_string())
}

fn named(name: &str) -> (&'static str, String) {
    (
        "sc.toml",
        BASE.replace("name = \"robust2\"", &format!("name = {name}")),
    )
}

fn run_row(r: &Row) {
    let dir = case_dir(r.name);
    for (f, content) in &r.files {
        let p = dir.join(f);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        match content.strip_prefix("->") {
            Some(target) => std::os::unix::fs::symlink(target, &p).unwrap(),
            None => std::fs::write(&p, content).unwrap(),
        }
    }
    let before = snapshot(&dir);
    let out = bin().args(&r.args).current_dir(&dir).output().unwrap();
    let code = out.status.code().unwrap_or(-1);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(code, r.code, "{}: exit code; stderr: {err}", r.name);
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{}: not one line: {err}",
        r.name
    );
    for w in &r.want {
        assert!(err.contains(w), "{}: `{w}` missing: {err}", r.name);
    }
    assert!(!err.contains("panicked"), "{}: {err}", r.name);
    let after = snapshot(&dir);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>(),
        "{}: files created or removed",
        r.name
    );
    assert!(before == after, "{}: a file was overwritten", r.name);
}

/// Issue 15, item 1: inputs and other files are never overwritten; names stay inside `out/`.
#[test]
fn outputs_never_replace_inputs_table() {
    let run = |o: &'static str| vec!["run", "sc.toml", "-o", o, "--duration", "0.01"];
    let rows = vec![
        row(
            "run-o-is-the-scenario",
            vec![sc()],
            run("sc.toml"),
            2,
            vec!["-o", "sc.toml", "is the scenario file"],
        ),
        row(
            "run-o-is-the-scenario-via-dotdot",
            vec![sc(), ("d/x", "x".into())],
            run("d/../sc.toml"),
            2,
            vec!["-o", "is the scenario file"],
        ),
        row(
            "run-o-equals-counts-json",
            vec![sc()],
            vec![
                "run",
                "sc.toml",
                "-o",
                "out.mcap",
                "--counts-json",
                "out.mcap",
                "--duration",
                "0.01",
            ],
            2,
            vec!["--counts-json", "out.mcap", "is the -o output"],
        ),
        row(
            "run-o-symlink-to-a-file",
            vec![
                sc(),
                ("victim.txt", "precious".into()),
                ("link.mcap", "->victim.txt".into()),
            ],
            run("link.mcap"),
            2,
            vec!["-o", "link.mcap", "symbolic link", "--follow-symlinks"],
        ),
        row(
            "run-o-symlink-to-the-scenario-followed",
            vec![sc(), ("link.mcap", "->sc.toml".into())],
            vec![
                "--follow-symlinks",
                "run",
                "sc.toml",
                "-o",
                "link.mcap",
                "--duration",
                "0.01",
            ],
            2,
            vec!["-o", "link.mcap", "is the scenario file"],
        ),
        row(
            "run-o-hard-link-to-the-scenario",
            vec![sc()],
            vec!["run", "sc.toml", "-o", "hard.mcap", "--duration", "0.01"],
            2,
            vec!["-o", "hard.mcap", "is the scenario file"],
        ),
        row(
            "run-o-is-the-csv-input",
            vec![
                (
                    "sc.toml",
                    format!("{BASE}[excitation]\nkind = \"csv\"\npath = \"f.csv\"\n"),
                ),
                ("f.csv", "0,0\n1e-3,5\n".into()),
            ],
            run("f.csv"),
            2,
            vec!["-o", "f.csv", "an input file of the scenario"],
        ),
        row(
            "impulse-csv-is-the-scenario",
            vec![sc()],
            vec!["impulse", "sc.toml", "--csv", "sc.toml"],
            2,
            vec!["--csv", "is the scenario file"],
        ),
        row(
            "impulse-plot-is-the-csv",
            vec![sc()],
            vec!["impulse", "sc.toml", "--csv", "a.csv", "--plot", "a.csv"],
            2,
            vec!["--plot", "a.csv", "is the --csv output"],
        ),
        row(
            "impulse-csv-symlink",
            vec![
                sc(),
                ("victim.txt", "precious".into()),
                ("l.csv", "->victim.txt".into()),
            ],
            vec!["impulse", "sc.toml", "--csv", "l.csv"],
            2,
            vec!["--csv", "l.csv", "symbolic link"],
        ),
        row(
            "output-path-in-scenario-is-the-scenario",
            vec![("sc.toml", format!("{BASE}path = \"sc.toml\"\n"))],
            vec!["run", "sc.toml", "--duration", "0.01"],
            2,
            vec!["output.path", "is the scenario file"],
        ),
        row(
            "run-o-fifo-refused",
            vec![sc()],
            run("fifo.mcap"),
            2,
            vec!["-o", "fifo.mcap", "FIFO"],
        ),
        // names with separators never leave out/ (the refusal here is the FIFO at the name
        // the sanitised default would use: proves where it points without running)
        row(
            "default-name-escape",
            vec![
                named("\"../../ESCAPED\""),
                ("out/_.._ESCAPED.mcap", "->victim".into()),
                ("victim", "precious".into()),
            ],
            vec!["run", "sc.toml", "--duration", "0.01"],
            2,
            vec!["out/_.._ESCAPED.mcap", "symbolic link"],
        ),
        row(
            "default-name-empty",
            vec![
                named("\"\""),
                ("out/run.mcap", "->victim".into()),
                ("victim", "precious".into()),
            ],
            vec!["run", "sc.toml", "--duration", "0.01"],
            2,
            vec!["out/run.mcap", "symbolic link"],
        ),
        row(
            "default-name-newline",
            vec![
                named("\"a\\nb\""),
                ("out/a_b.mcap", "->victim".into()),
                ("victim", "precious".into()),
            ],
            vec!["run", "sc.toml", "--duration", "0.01"],
            2,
            vec!["out/a_b.mcap", "symbolic link"],
        ),
    ];
    for r in &rows {
        if r.name == "run-o-hard-link-to-the-scenario" {
            let dir = case_dir(r.name);
            std::fs::write(dir.join("sc.toml"), BASE).unwrap();
            std::fs::hard_link(dir.join("sc.toml"), dir.join("hard.mcap")).unwrap();
            let before = snapshot(&dir);
            let out = bin().args(&r.args).current_dir(&dir).output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(r.code), "{err}");
            for w in &r.want {
                assert!(err.contains(w), "{}: `{w}` missing: {err}", r.name);
            }
            assert!(before == snapshot(&dir), "{}: changed", r.name);
            continue;
        }
        if r.name == "run-o-fifo-refused" {
            let dir = case_dir(r.name);
            std::fs::write(dir.join("sc.toml"), BASE).unwrap();
            let st = Command::new("mkfifo")
                .arg(dir.join("fifo.mcap"))
                .status()
                .unwrap();
            assert!(st.success());
            let out = bin().args(&r.args).current_dir(&dir).output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(r.code), "{err}");
            for w in &r.want {
                assert!(err.contains(w), "{}: `{w}` missing: {err}", r.name);
            }
            continue;
        }
        run_row(r);
    }
}

/// A good run leaves exactly its outputs (no temporary file) and a sanitised default name.
#[test]
fn successful_outputs_leave_no_temporary_files() {
    let dir = case_dir("success");
    std::fs::write(
        dir.join("sc.toml"),
        BASE.replace("name = \"robust2\"", "name = \"../.hidden/x\""),
    )
    .unwrap();
    let out = bin()
        .args([
            "run",
            "sc.toml",
            "--duration",
            "0.01",
            "--counts-json",
            "c.json",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files: Vec<_> = snapshot(&dir).into_keys().collect();
    assert_eq!(
        files,
        vec![
            PathBuf::from("c.json"),
            PathBuf::from("out"),
            PathBuf::from("out/_.hidden_x.mcap"),
            PathBuf::from("sc.toml"),
        ]
    );
    // an existing output is replaced whole (rename), never partly
    let out = bin()
        .args(["impulse", "sc.toml", "--csv", "s.csv", "--plot", "p.svg"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(out.status.success());
    let n = snapshot(&dir).len();
    assert_eq!(n, 6, "{:?}", snapshot(&dir).keys().collect::<Vec<_>>());
}

/// The automatic-mesh estimate that bounds the mesh before it is built is exactly the count of
/// the mesh `discretisation::plan` builds (every shipped scenario with its mesh made automatic).
#[test]
fn automatic_mesh_estimate_is_the_built_mesh() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let mut s = dthsim::scenario::Scenario::load(&p).unwrap();
        s.mesh.resolution = None;
        let plan = dthsim::discretisation::scenario_plan(&s);
        let built = dthsim::model::Mesh::build(&s.string, plan.resolution).element_count();
        let est = dthsim::scenario::bounds::automatic_mesh_elements(&s);
        assert_eq!(est, built as f64, "{}", p.display());
        n += 1;
    }
    assert!(n >= 8, "{n} scenarios");
}

/// Issue 15, item 4: `--live` on anything but loopback needs `--live-public`.
#[test]
fn live_public_address_needs_the_flag() {
    let rows = vec![row(
        "live-all-interfaces",
        vec![sc()],
        vec![
            "run",
            "sc.toml",
            "-o",
            "o.mcap",
            "--duration",
            "0.01",
            "--live",
            "0.0.0.0:0",
            "--live-wait",
            "0",
        ],
        2,
        vec!["--live", "0.0.0.0:0", "--live-public"],
    )];
    for r in &rows {
        run_row(r);
    }
    // with the flag: a warning on stderr, and the run goes ahead
    let dir = case_dir("live-public-ok");
    std::fs::write(dir.join("sc.toml"), BASE).unwrap();
    let out = bin()
        .args([
            "run",
            "sc.toml",
            "-o",
            "o.mcap",
            "--duration",
            "0.01",
            "--live",
            "0.0.0.0:0",
            "--live-wait",
            "0",
            "--live-public",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("warning: live: listening on 0.0.0.0"), "{err}");
}

/// Issue 15, item 4: an idle TCP connection to the live server (no WebSocket handshake, never
/// reads) does not keep the process alive: it exits within 2 s of the end of the run (the
/// run's own wall time is printed on stdout; the process's lifetime is measured here).
#[test]
fn live_with_an_idle_connection_exits_within_two_seconds() {
    use std::io::BufRead;
    let dir = case_dir("live-idle");
    std::fs::write(dir.join("sc.toml"), BASE).unwrap();
    let t0 = std::time::Instant::now();
    let mut child = bin()
        .args([
            "run",
            "sc.toml",
            "-o",
            "o.mcap",
            "--duration",
            "40",
            "--live",
            "127.0.0.1:0",
            "--live-wait",
            "0",
        ])
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if let Some(rest) = line.strip_prefix("live: ws://127.0.0.1:") {
                let port: String = rest.chars().take_while(char::is_ascii_digit).collect();
                let _ = tx.send(port.parse::<u16>().unwrap());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let port = rx
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("no live address printed");
    // idle: connected, nothing sent, nothing read
    let idle = std::net::TcpStream::connect(("127.0.0.1", port)).expect("connect");
    let out = child.wait_with_output().unwrap();
    let lifetime = t0.elapsed().as_secs_f64();
    let err = reader.join().unwrap();
    drop(idle);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{err}");
    let wall: f64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("wall time "))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no wall time: {stdout}"));
    // process start-up before the run's clock starts is a few ms; 2 s is the requirement
    assert!(
        lifetime <= wall + 2.0,
        "exited {:.2} s after the run's end (lifetime {lifetime:.2} s, run {wall:.2} s)",
        lifetime - wall
    );
}

/// Issue 15, item 9: a run killed with SIGKILL leaves its temporary file (no output at the
/// target); `dthsim recover` rewrites it into a valid indexed file that the official Python
/// reader (`mcap`, indexed `iter_messages`) reads, holding every complete chunk: every message
/// a stream reader finds in the killed file, from t = 0 without a gap. What a crash can lose
/// is the open chunk, which is closed once it spans `CHUNK_SPAN_NS` (0.1 s simulated): checked
/// on every complete chunk of the killed file.
#[test]
fn sigkilled_run_is_recovered_with_every_complete_chunk() {
    let dir = case_dir("sigkill");
    std::fs::write(dir.join("sc.toml"), BASE).unwrap();
    let mut child = bin()
        .args([
            "run",
            "sc.toml",
            "-o",
            "o.mcap",
            "--duration",
            "100000",
            "--yes",
        ])
        .current_dir(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(3000));
    child.kill().unwrap(); // SIGKILL
    let _ = child.wait();
    assert!(
        !dir.join("o.mcap").exists(),
        "a killed run left a file at the target"
    );
    let partial: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".partial"))
        .collect();
    assert_eq!(partial.len(), 1, "{partial:?}");
    let bytes = std::fs::read(&partial[0]).unwrap();
    // complete chunks of the killed file: each spans at most CHUNK_SPAN_NS
    let mut chunks = 0;
    for rec in mcap::read::LinearReader::new_with_options(
        &bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .unwrap()
    {
        match rec {
            Ok(mcap::records::Record::Chunk { header, .. }) => {
                chunks += 1;
                assert!(
                    header.message_end_time - header.message_start_time
                        <= dthsim::output::CHUNK_SPAN_NS,
                    "chunk spans {} ns",
                    header.message_end_time - header.message_start_time
                );
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    assert!(chunks >= 2, "only {chunks} complete chunks");
    // what a stream reader gets out of the killed file
    let mut streamed = 0u64;
    let mut last_ns = 0u64;
    for m in
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .unwrap()
    {
        match m {
            Ok(m) => {
                streamed += 1;
                last_ns = last_ns.max(m.log_time);
            }
            Err(_) => break,
        }
    }
    let out = bin()
        .args(["recover", partial[0].to_str().unwrap(), "-o", "rec.mcap"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("recovered"), "{stdout}");
    // the official Python reader, indexed: count and last time
    let py = "import sys\nfrom mcap.reader import make_reader\nr = make_reader(open(sys.argv[1], 'rb'))\nn = 0\nlast = 0\nprobes = 0\nfor s, c, m in r.iter_messages():\n    n += 1\n    last = max(last, m.log_time)\n    probes += c.topic == '/probes'\nst = [m for m in r.iter_metadata() if m.name == 'run_status'][0].metadata\nprint(n, last, probes, st['status'])\n";
    let out = Command::new("python3")
        .args(["-c", py, dir.join("rec.mcap").to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let f: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(f[0].parse::<u64>().unwrap(), streamed, "{text}");
    assert_eq!(f[1].parse::<u64>().unwrap(), last_ns, "{text}");
    assert_eq!(f[3], "recovered", "{text}");
    // no gap: one /probes sample per 1 ms (sample_rate_hz = 1000) from t = 0
    let probes: u64 = f[2].parse().unwrap();
    assert_eq!(probes, last_ns / 1_000_000 + 1, "{text}");
    assert!(last_ns > 2 * dthsim::output::CHUNK_SPAN_NS, "{text}");
}

fn shipped(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(name),
    )
    .unwrap()
}

/// Replaces the value of the first `key = ...` line after `after` in `text`.
fn set_after(text: &str, after: &str, key: &str, value: &str) -> String {
    let i = text.find(after).unwrap();
    let j = i + text[i..].find(&format!("\n{key} =")).unwrap() + 1;
    let k = j + text[j..].find('\n').unwrap();
    format!("{}{key} = {value}{}", &text[..j], &text[k..])
}

/// Issue 15, items 2, 3, 5, 6 and 7: every count derived from input is bounded before it is
/// allocated or looped, with the estimate in the message; absurd magnitudes are refused with
/// the key; special files are refused; an unresolved contact is refused. No file is created.
#[test]
fn bounds_table() {
    let contact = shipped("contact-granite-4in.toml");
    let paper = shipped("paper-l4-60m.toml");
    let csv_scenario = |periodic: bool| {
        format!("{BASE}[excitation]\nkind = \"csv\"\npath = \"f.csv\"\nperiodic = {periodic}\n")
    };
    let many_rows: String = (0..=600)
        .map(|i| format!("{:e},{}\n", i as f64 * 1e-6, i % 3))
        .collect();
    let rows = vec![
        row(
            "contact-period-subnormal",
            vec![(
                "sc.toml",
                set_after(&contact, "[contact]", "period_s", "1e-320"),
            )],
            vec!["check", "sc.toml"],
            2,
            vec!["contact.period_s = 1e-320", "magnitude"],
        ),
        row(
            "length-1e-300",
            vec![(
                "sc.toml",
                BASE.replace("length_m = 20.0", "length_m = 1e-300"),
            )],
            vec!["modes", "sc.toml"],
            2,
            vec!["string.sections[0].length_m = 1e-300", "magnitude"],
        ),
        row(
            "area-subnormal",
            vec![(
                "sc.toml",
                BASE.replace("area_m2 = 0.0057", "area_m2 = 1e-320"),
            )],
            vec!["check", "sc.toml"],
            2,
            vec!["area_m2 = 1e-320", "magnitude"],
        ),
        row(
            "automatic-mesh-1e6-m",
            vec![(
                "sc.toml",
                paper.replace("length_m = 60.0", "length_m = 1e6"),
            )],
            vec!["check", "sc.toml"],
            2,
            vec!["mesh = (automatic)", "elements", "more than 200000"],
        ),
        row(
            "scenario-dev-zero",
            vec![],
            vec!["check", "/dev/zero"],
            2,
            vec!["/dev/zero", "is a device"],
        ),
        row(
            "csv-dev-zero",
            vec![("sc.toml", csv_scenario(false).replace("f.csv", "/dev/zero"))],
            vec!["check", "sc.toml"],
            2,
            vec!["/dev/zero", "is a device"],
        ),
        row(
            "csv-time-subnormal",
            vec![
                ("sc.toml", csv_scenario(true)),
                ("f.csv", "0,0\n1e-320,5\n2e-320,0\n".into()),
            ],
            vec!["check", "sc.toml"],
            2,
            vec!["f.csv: row 2", "1e-320", "magnitude"],
        ),
        row(
            "periodic-csv-too-many-rows",
            vec![("sc.toml", csv_scenario(true)), ("f.csv", many_rows)],
            vec!["check", "sc.toml"],
            2,
            vec!["601 data rows", "at most 500"],
        ),
        row(
            "dt-1e-10-needs-yes",
            vec![sc()],
            vec![
                "run",
                "sc.toml",
                "-o",
                "o.mcap",
                "--dt",
                "1e-10",
                "--duration",
                "1",
            ],
            2,
            vec!["--yes", "estimated wall time", "1.000e10 steps"],
        ),
        row(
            "duration-5e5-needs-yes",
            vec![sc()],
            vec!["run", "sc.toml", "-o", "o.mcap", "--duration", "5e5"],
            2,
            vec!["--yes", "estimate for 500000 s"],
        ),
        row(
            "blows-bounded-even-with-yes",
            vec![sc()],
            vec![
                "run",
                "sc.toml",
                "-o",
                "o.mcap",
                "--duration",
                "1e6",
                "--yes",
            ],
            2,
            vec!["--duration", "2.000e7 blows", "more than 1e7"],
        ),
        row(
            "resonance-max-length",
            vec![("sc.toml", paper.clone())],
            vec!["resonance", "sc.toml", "--max-length", "1e12"],
            2,
            vec!["--max-length", "candidate lengths"],
        ),
        row(
            "contact-1e15-unresolved",
            vec![(
                "sc.toml",
                set_after(&contact, "[contact.piston_bit]", "stiffness_n_m", "1e15"),
            )],
            vec!["run", "sc.toml", "-o", "o.mcap", "--duration", "0.01"],
            2,
            vec![
                "integration.dt_s",
                "steps per half period",
                "--allow-unresolved",
            ],
        ),
    ];
    for r in &rows {
        run_row(r);
    }
}
