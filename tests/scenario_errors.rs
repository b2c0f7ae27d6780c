//! Bad scenario files: each gets a one-line error naming the file, the key path, the value and
//! what is allowed, exit code 2, and no panic. Runs the real binary.

use std::path::PathBuf;

const GOOD: &str = r#"
name = "t"
[[string.sections]]
length_m = 100.0
area_m2 = 0.0057
density_kg_m3 = 7850.0
youngs_modulus_pa = 2.06e11
[mesh]
elements = 200
mass = "mixed"
[damping]
kind = "modal"
ratio = 0.001
"#;

mod common;
use common::run;

fn write(name: &str, text: &str) -> PathBuf {
    let p = common::temp_dir("scenario-errors").join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn good_scenario_passes_check() {
    let p = write("good", GOOD);
    let (code, out, err) = run(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("200 elements"), "{out}");
}

#[test]
fn bad_scenarios_get_one_line_errors() {
    // (case, text, fragments the message must contain: key path, value, what is allowed)
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("unknown-key", GOOD.replace("ratio = 0.001", "ratio = 0.001\nraito = 2"), vec!["damping.raito", "unknown field", "expected one of"]),
        ("negative-length", GOOD.replace("length_m = 100.0", "length_m = -5.0"), vec!["string.sections[0].length_m", "-5", "> 0"]),
        ("zero-length", GOOD.replace("length_m = 100.0", "length_m = 0.0"), vec!["string.sections[0].length_m", "= 0", "> 0"]),
        ("zero-elements", GOOD.replace("elements = 200", "elements = 0"), vec!["mesh.elements", "= 0", ">= 1"]),
        ("missing-field", GOOD.replace("density_kg_m3 = 7850.0\n", ""), vec!["string.sections[0]", "missing field", "density_kg_m3"]),
        ("wrong-type", GOOD.replace("length_m = 100.0", "length_m = \"long\""), vec!["string.sections[0].length_m", "\"long\"", "expected f64"]),
        ("non-finite", GOOD.replace("youngs_modulus_pa = 2.06e11", "youngs_modulus_pa = inf"), vec!["string.sections[0].youngs_modulus_pa", "inf", "finite"]),
        ("nan", GOOD.replace("area_m2 = 0.0057", "area_m2 = nan"), vec!["string.sections[0].area_m2", "NaN", "finite"]),
        ("area-and-diameter", GOOD.replace("area_m2 = 0.0057", "area_m2 = 0.0057\nouter_diameter_m = 0.089"), vec!["string.sections[0].area_m2", "0.0057", "not both"]),
        ("inner-ge-outer", GOOD.replace("area_m2 = 0.0057", "outer_diameter_m = 0.089\ninner_diameter_m = 0.09"), vec!["string.sections[0].inner_diameter_m", "0.09", "smaller than outer_diameter_m"]),
        ("no-area", GOOD.replace("area_m2 = 0.0057\n", ""), vec!["string.sections[0].area_m2", "(missing)", "outer_diameter_m"]),
        ("no-sections", GOOD.split("[mesh]").nth(1).map(|r| format!("[string]\nsections = []\n[mesh]{r}")).unwrap(), vec!["string.sections", "[]", "at least one"]),
        ("fewer-elements-than-sections", GOOD.replace("[mesh]", "[[string.sections]]\nlength_m = 5.0\narea_m2 = 0.01\ndensity_kg_m3 = 7850.0\nyoungs_modulus_pa = 2.06e11\n[mesh]").replace("elements = 200", "elements = 1"), vec!["mesh.elements", "= 1", "number of sections (2)"]),
        ("elements-and-size", GOOD.replace("elements = 200", "elements = 200\nelement_size_m = 0.1"), vec!["mesh.element_size_m", "0.1", "not both"]),
        ("bad-mass", GOOD.replace("mass = \"mixed\"", "mass = \"heavy\""), vec!["mesh.mass", "\"heavy\"", "\"consistent\", \"lumped\" or \"mixed\""]),
        ("bad-damping-kind", GOOD.replace("kind = \"modal\"", "kind = \"coulomb\""), vec!["damping.kind", "\"coulomb\"", "\"modal\""]),
        ("ratio-out-of-range", GOOD.replace("ratio = 0.001", "ratio = 1.5"), vec!["damping.ratio", "1.5", "[0, 1)"]),
        ("ratio-with-rayleigh-key", GOOD.replace("ratio = 0.001", "ratio = 0.001\nbeta_s = 1e-6"), vec!["damping.beta_s", "0.000001", "not used with damping.kind = \"modal\""]),
        ("spring-without-stiffness", format!("{GOOD}\n[top]\nkind = \"spring\"\n"), vec!["top.stiffness_n_m", "(missing)", "required"]),
        ("bad-top", format!("{GOOD}\n[top]\nkind = \"clamped\"\n"), vec!["top.kind", "\"clamped\"", "\"free\", \"fixed\" or \"spring\""]),
        ("contact-without-table", format!("{GOOD}\n[bottom]\nkind = \"contact\"\n"), vec!["contact", "(missing)", "[contact] table is required"]),
        ("probe-outside", format!("{GOOD}\n[[output.probes]]\ndepth_m = 150.0\n"), vec!["output.probes[0].depth_m", "150", "0 <= depth_m <= 100"]),
        ("dt-negative", format!("{GOOD}\n[integration]\ndt_s = -1e-5\n"), vec!["integration.dt_s", "-0.00001", "> 0"]),
        ("duration-below-dt", format!("{GOOD}\n[integration]\ndt_s = 1e-3\nduration_s = 1e-4\n"), vec!["integration.duration_s", "0.0001", ">= integration.dt_s"]),
        ("bad-method", format!("{GOOD}\n[integration]\nmethod = \"euler\"\n"), vec!["integration.method", "\"euler\"", "\"average_acceleration\""]),
        ("syntax", GOOD.replace("length_m = 100.0", "length_m = = 100.0"), vec!["TOML syntax error", ":4:"]),
        ("top-level-unknown", format!("colour = \"red\"\n{GOOD}"), vec!["colour", "unknown field"]),
    ];
    for (name, text, want) in cases {
        let p = write(name, &text);
        let path = p.to_str().unwrap();
        for cmd in ["check", "modes"] {
            let (code, out, err) = run(&[cmd, path]);
            assert_eq!(
                code, 2,
                "{name} ({cmd}): exit {code}, stderr: {err}, stdout: {out}"
            );
            assert!(!err.contains("panicked"), "{name}: {err}");
            let lines: Vec<&str> = err.lines().collect();
            assert_eq!(lines.len(), 1, "{name}: not one line: {err}");
            assert!(lines[0].contains(path), "{name}: file not named: {err}");
            for w in &want {
                assert!(lines[0].contains(w), "{name}: `{w}` missing in: {err}");
            }
            assert!(out.is_empty(), "{name}: printed output: {out}");
        }
    }
}

#[test]
fn missing_file_and_bad_flags() {
    let (code, _, err) = run(&["check", "/nonexistent/dir/s.toml"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("/nonexistent/dir/s.toml") && err.contains("cannot read"),
        "{err}"
    );
    let p = write("good2", GOOD);
    let (code, _, err) = run(&["modes", p.to_str().unwrap(), "--count", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--count") && err.contains("1..=100000"),
        "{err}"
    );
    let (code, _, err) = run(&["modes", p.to_str().unwrap(), "--count", "ten"]);
    assert_eq!(code, 2, "{err}");
    assert!(!err.contains("panicked"));
}
