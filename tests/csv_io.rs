//! CSV in and out (issue 19): the recorders of `dthsim run --csv DIR` / `[output] csv` hold the
//! MCAP file's values to the last digit, their per-blow table agrees with the time histories,
//! they go through the safe-output path (never an input, complete or absent); force histories
//! saved by spreadsheets (BOM, `;`, quotes, decimal commas) read like the plain file, and a bad
//! cell is named by file, row, column and value.

use std::path::{Path, PathBuf};

mod common;
use common::run;

fn tmp(name: &str) -> PathBuf {
    common::temp_dir("csv-io").join(name)
}

/// A small periodic scenario (physical formulation, 2 ms period so a short run has blows).
fn small(name: &str, output_extra: &str, excitation: &str) -> PathBuf {
    let text = format!(
        r#"
name = "{name}"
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
{excitation}
[output]
sample_rate_hz = 5000.0
field_rate_hz = 10.0
{output_extra}
[[output.probes]]
name = "x0.3l, \"quoted\""
depth_fraction = 0.3
[[output.probes]]
name = "bottom"
depth_fraction = 1.0
"#
    );
    let p = tmp(&format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// A table as (header, rows of raw cells).
fn read_table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// The `dthsim export` table of `topic` of `mcap`.
fn export(mcap: &Path, topic: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let out = tmp(&format!(
        "{}-{}.csv",
        mcap.file_stem().unwrap().to_string_lossy(),
        topic.trim_start_matches('/')
    ));
    let (code, _, err) = run(&[
        "export",
        mcap.to_str().unwrap(),
        "--topic",
        topic,
        "--csv",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    read_table(&out)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// Every column `ours` of the recorder's table equals, character for character, the column
/// `theirs` of the MCAP export, row by row.
fn assert_same(
    (h1, r1): &(Vec<String>, Vec<Vec<String>>),
    (h2, r2): &(Vec<String>, Vec<Vec<String>>),
    pairs: &[(&str, &str)],
) {
    assert_eq!(r1.len(), r2.len(), "row counts differ");
    assert!(r1.len() > 10, "too few rows: {}", r1.len());
    for (ours, theirs) in pairs {
        let (a, b) = (column(h1, ours), column(h2, theirs));
        for (k, (x, y)) in r1.iter().zip(r2).enumerate() {
            assert_eq!(
                x[a], y[b],
                "row {k}: {ours} = {} but MCAP {theirs} = {}",
                x[a], y[b]
            );
            // and as numbers (the text is the shortest round-trip form of one f64)
            assert_eq!(x[a].parse::<f64>().ok(), y[b].parse::<f64>().ok());
        }
    }
}

#[test]
fn csv_tables_equal_the_mcap_file() {
    let sc = small("csvrun", "", "");
    let mcap = tmp("csvrun.mcap");
    let dir = tmp("csvrun-tables");
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "0.12",
        "-o",
        mcap.to_str().unwrap(),
        "--csv",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let probes = read_table(&dir.join("probes.csv"));
    let names = ["x0.3l, \"quoted\"", "bottom"];
    let (h, _) = &probes;
    assert_eq!(h.len(), 1 + 3 * names.len(), "{h:?}");
    let mut pairs = vec![("t_s".to_string(), "t_s".to_string())];
    for (i, n) in names.iter().enumerate() {
        for q in ["u_rel_m", "v_rel_m_s", "stress_pa"] {
            pairs.push((format!("{q}[{n}]"), format!("{q}[{i}]")));
        }
    }
    let pairs: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    assert_same(&probes, &export(&mcap, "/probes"), &pairs);
    let force = read_table(&dir.join("force.csv"));
    assert_same(
        &force,
        &export(&mcap, "/force"),
        &[("t_s", "t_s"), ("bottom_force_n", "bottom_force_n")],
    );
    let energy_cols = [
        "t_s",
        "kinetic_relative_j",
        "kinetic_rigid_j",
        "strain_j",
        "dissipated_j",
        "external_work_j",
        "residual_j",
    ];
    let pairs: Vec<(&str, &str)> = energy_cols.iter().map(|c| (*c, *c)).collect();
    assert_same(
        &read_table(&dir.join("energy.csv")),
        &export(&mcap, "/energy"),
        &pairs,
    );

    // The blow table: the paper pulse repeats every T (read from the table itself); each row's
    // extremes are those of force.csv and probes.csv over [start, end), recomputed here.
    let (bh, blows) = read_table(&dir.join("blows.csv"));
    assert!(blows.len() >= 2, "{blows:?}");
    let (fh, frows) = &force;
    let (ph, prows) = &probes;
    let num = |s: &str| s.parse::<f64>().unwrap();
    for (k, b) in blows.iter().enumerate() {
        assert_eq!(b[column(&bh, "blow")], (k + 1).to_string());
        let (t0, t1) = (
            num(&b[column(&bh, "start_s")]),
            num(&b[column(&bh, "end_s")]),
        );
        let inside = |row: &Vec<String>, h: &[String]| {
            let t = num(&row[column(h, "t_s")]);
            t >= t0 && t < t1
        };
        let fmax = frows
            .iter()
            .filter(|r| inside(r, fh))
            .map(|r| num(&r[column(fh, "bottom_force_n")]))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(num(&b[column(&bh, "max_bottom_force_n")]), fmax, "blow {k}");
        let c = column(ph, "stress_pa[bottom]");
        let smax = prows
            .iter()
            .filter(|r| inside(r, ph))
            .map(|r| num(&r[c]).abs())
            .fold(0.0, f64::max);
        assert_eq!(
            num(&b[column(&bh, "abs_stress_pa[bottom]")]),
            smax,
            "blow {k}"
        );
        let complete = b[column(&bh, "complete")].as_str();
        assert_eq!(
            complete,
            if k + 1 < blows.len() { "1" } else { "0" },
            "blow {k}"
        );
    }
}

#[test]
fn output_csv_key_and_refusals() {
    // `[output] csv` writes the tables without the flag
    let dir = tmp("keyed-tables");
    let sc = small("keyed", &format!("csv = {:?}", dir.to_str().unwrap()), "");
    let mcap = tmp("keyed.mcap");
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "0.002",
        "-o",
        mcap.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for t in ["probes.csv", "force.csv", "energy.csv", "blows.csv"] {
        assert!(dir.join(t).is_file(), "{t} missing");
    }
    // a table that would replace the scenario's force history is refused before any work
    let hist_dir = tmp("hist");
    std::fs::create_dir_all(&hist_dir).unwrap();
    let hist = hist_dir.join("force.csv");
    std::fs::write(&hist, "time_s,force_n\n0,0\n1e-3,1000\n2e-3,0\n").unwrap();
    let sc = hist_dir.join("tab.toml");
    let text = std::fs::read_to_string(small(
        "tab",
        "",
        "[excitation]\nkind = \"csv\"\npath = \"force.csv\"\nperiodic = true\nperiod_s = 0.002",
    ))
    .unwrap();
    std::fs::write(&sc, text).unwrap();
    let mcap = tmp("tab.mcap");
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "--duration",
        "0.002",
        "-o",
        mcap.to_str().unwrap(),
        "--csv",
        hist_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--csv") && err.contains("force.csv") && err.contains("input file"),
        "{err}"
    );
    assert!(!mcap.exists(), "a refused run wrote its MCAP file");
    assert_eq!(
        std::fs::read_to_string(&hist).unwrap(),
        "time_s,force_n\n0,0\n1e-3,1000\n2e-3,0\n"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&hist_dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // --csv naming a file is refused
    let (code, _, err) = run(&[
        "run",
        sc.to_str().unwrap(),
        "-o",
        mcap.to_str().unwrap(),
        "--csv",
        hist.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--csv") && err.contains("not a folder"),
        "{err}"
    );
}

/// The same triangle pulse written as a spreadsheet might: `impulse` reads each like the
/// plain file (identical report but for the file name).
#[test]
fn spreadsheet_force_histories_read_like_the_plain_file() {
    let plain = "time_s,force_n\n0,0\n0.0005,1000\n0.001,0\n";
    let variants: [(&str, &[u8]); 4] = [
        ("plain", plain.as_bytes()),
        (
            "bom-semicolon-decimal-comma",
            "\u{feff}\"time_s\";\"force_n\"\r\n0;0\r\n0,0005;1000\r\n0,001;0\r\n".as_bytes(),
        ),
        (
            "quoted",
            "\u{feff}# from a logger\n\"time_s\",\"force_n\"\n\"0\",\"0\"\n\"0.0005\",\"1000\"\n\"0.001\",\"0\"\n"
                .as_bytes(),
        ),
        (
            "semicolon",
            "time_s;force_n\n0;0\n5e-4;1e3\n1e-3;0\n\n".as_bytes(),
        ),
    ];
    let mut reports = Vec::new();
    for (name, bytes) in variants {
        let dir = tmp(&format!("sheet-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("pulse.csv"), bytes).unwrap();
        let sc = dir.join("s.toml");
        let text = std::fs::read_to_string(small(
            &format!("sheet-{name}"),
            "",
            "[excitation]\nkind = \"csv\"\npath = \"pulse.csv\"\nperiodic = true\nperiod_s = 0.002",
        ))
        .unwrap();
        std::fs::write(&sc, text.replace(&format!("sheet-{name}"), "sheet")).unwrap();
        let (code, out, err) = run(&["impulse", sc.to_str().unwrap()]);
        assert_eq!(code, 0, "{name}: {err}");
        reports.push((name, out.replace(dir.to_str().unwrap(), "DIR")));
    }
    for (name, r) in &reports[1..] {
        assert_eq!(r, &reports[0].1, "{name} differs from the plain file");
    }
}

#[test]
fn bad_cell_is_named_by_file_row_column_and_value() {
    let dir = tmp("badcell");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("pulse.csv"),
        "\u{feff}time_s;force_n\n0;0\n0,0005;1 000\n0,001;0\n",
    )
    .unwrap();
    let sc = dir.join("s.toml");
    let text = std::fs::read_to_string(small(
        "badcell",
        "",
        "[excitation]\nkind = \"csv\"\npath = \"pulse.csv\"",
    ))
    .unwrap();
    std::fs::write(&sc, text).unwrap();
    let (code, _, err) = run(&["check", sc.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("pulse.csv")
            && err.contains("row 3")
            && err.contains("column 2 (force_n)")
            && err.contains("\"1 000\""),
        "{err}"
    );
    // the README's example message, verbatim
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let shown = "pulse.csv: row 3: column 2 (force_n) = \"1 000\": must be a finite number";
    assert!(err.contains(shown), "{err}");
    assert!(
        readme.contains(&format!("error: {shown}")),
        "README must show: {shown}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// A run stopped by SIGINT finishes its tables like its MCAP file: every row whole, as many
/// rows as `/probes` messages, the last blow marked incomplete, no temporary file left.
#[test]
fn sigint_finishes_the_tables_with_the_mcap_file() {
    let sc = small("csvint", "", "");
    let mcap = tmp("csvint.mcap");
    let dir = tmp("csvint-tables");
    let o = common::run_then_signal(
        &[
            "run",
            sc.to_str().unwrap(),
            "-o",
            mcap.to_str().unwrap(),
            "--csv",
            dir.to_str().unwrap(),
            "--duration",
            "100000",
            "--yes",
        ],
        "INT",
        1500,
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    let (mh, mrows) = export(&mcap, "/probes");
    let text = std::fs::read_to_string(dir.join("probes.csv")).unwrap();
    assert!(text.ends_with('\n'));
    let (h, rows) = read_table(&dir.join("probes.csv"));
    assert_eq!(rows.len(), mrows.len());
    assert!(rows.len() > 10);
    let (ours, theirs) = (rows.last().unwrap(), mrows.last().unwrap());
    for (a, b) in [
        ("t_s", "t_s"),
        ("stress_pa[bottom]", "stress_pa[1]"),
        ("u_rel_m[bottom]", "u_rel_m[1]"),
    ] {
        assert_eq!(ours[column(&h, a)], theirs[column(&mh, b)], "{a}");
    }
    let (bh, blows) = read_table(&dir.join("blows.csv"));
    let last = blows.last().expect("a blow row");
    assert_eq!(last[column(&bh, "complete")], "0");
    let partial: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
        .collect();
    assert!(partial.is_empty(), "{partial:?}");
}
