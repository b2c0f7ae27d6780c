//! `dthsim xt`: the x-t diagram of a short run of scenarios/paper-l4-60m.toml with dense field
//! snapshots. The SVG must exist, hold as many snapshots as the file has in the window, and its
//! colour scale must be the max |stress| of those snapshots, computed here independently from
//! the MCAP file (mcap + serde_json, not the program's reader).

use std::path::PathBuf;

mod common;

fn dthsim(args: &[&str]) -> std::process::Output {
    common::bin().args(args).output().expect("dthsim runs")
}

fn temp() -> PathBuf {
    common::temp_dir("xt")
}

#[test]
fn xt_diagram_scale_is_the_window_max() {
    let d = temp();
    let scenario = d.join("l4-dense.toml");
    let base = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-l4-60m.toml"),
    )
    .unwrap();
    // 20 kHz field snapshots: 10 ms hold ~200 of them
    std::fs::write(
        &scenario,
        format!("{base}\n[output]\nfield_rate_hz = 20000.0\n"),
    )
    .unwrap();
    let mcap_path = d.join("l4.mcap");
    let r = dthsim(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "0.012",
        "-o",
        mcap_path.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let svg_path = d.join("xt.svg");
    let (from, to) = (0.002, 0.01);
    let r = dthsim(&[
        "xt",
        mcap_path.to_str().unwrap(),
        "--from",
        &from.to_string(),
        "--to",
        &to.to_string(),
        "-o",
        svg_path.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout).to_string();

    // Independent reading of the window's snapshots.
    let buf = std::fs::read(&mcap_path).unwrap();
    let (mut n, mut max_abs) = (0usize, 0.0f64);
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/field" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let t = v["t_s"].as_f64().unwrap();
        if t < from || t > to {
            continue;
        }
        n += 1;
        for s in v["stress_pa"].as_array().unwrap() {
            max_abs = max_abs.max(s.as_f64().unwrap().abs());
        }
    }
    // 8 ms at 20 kHz: about 160 snapshots (the sampling instants fall on time steps)
    assert!((150..=170).contains(&n), "{n} snapshots in the window");
    assert!(
        stdout.contains(&format!("({n} snapshots x ")),
        "stdout: {stdout}"
    );
    // the wave front has reached the window: a non-trivial stress
    assert!(max_abs > 1e6, "max |stress| = {max_abs} Pa");

    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let key = "colour scale +-max |stress| = +-";
    let at = svg
        .find(key)
        .expect("the colour scale is stated in the title")
        + key.len();
    let printed: f64 = svg[at..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // printed with 6 decimals in MPa: rounding error at most 0.5e-6 MPa (plus the f64
    // rounding of the product, far smaller)
    assert!(
        (printed - max_abs * 1e-6).abs() <= 0.5e-6 * (1.0 + 1e-9),
        "scale {printed} MPa, window max {} MPa",
        max_abs * 1e-6
    );
    // the extreme of the window maps to the end of the scale: its colour is drawn (the
    // diverging map's red end for tension, blue for compression)
    assert!(
        svg.contains("#B2182B") || svg.contains("#2166AC"),
        "no cell at the end of the colour scale"
    );
    // the colour bar is labelled in MPa
    assert!(svg.contains("stress (MPa)"));

    // a window without enough snapshots is refused, naming the remedy
    let r = dthsim(&[
        "xt",
        mcap_path.to_str().unwrap(),
        "--from",
        "0.0100",
        "--to",
        "0.0101",
        "-o",
        d.join("few.svg").to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("field_rate_hz") && err.contains("at least 5"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!d.join("few.svg").exists());

    // a bad window is refused before the file is read
    let r = dthsim(&[
        "xt",
        mcap_path.to_str().unwrap(),
        "--from",
        "0.02",
        "--to",
        "0.01",
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("0 <= from < to"));
    let _ = std::fs::remove_dir_all(&d);
}
