//! `dthsim merge` checks every row of every part against the spec (issue 15 item 8, issue 20):
//! edited parameters, non-finite values, truncated, missing, foreign and special files are
//! refused with exit code 2 and a message naming the file and the row; the untouched parts
//! merge to exactly the unsharded CSV. Run through the release binary, as a user would.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn dthsim(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dthsim"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

/// A length map 12..15 m at 0.5 m (case 3 is 13.5 m) in a fresh folder; returns the folder.
fn setup(tag: &str) -> PathBuf {
    let dir = common::scratch_root().join(format!("dthsim-merge-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = root().join("scenarios/paper-l1-128m.toml");
    std::fs::write(
        dir.join("spec.toml"),
        format!(
            "name = \"m\"\nscenario = \"{}\"\nharmonics = 200\nstring_points = 4\noutput = \"out/m.csv\"\n\
             [lengths]\nstart_m = 12.0\nstop_m = 15.0\nstep_m = 0.5\n",
            scenario.display()
        ),
    )
    .unwrap();
    let o = dthsim(&dir, &["sweep", "spec.toml"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for k in 1..=3 {
        let o = dthsim(&dir, &["sweep", "spec.toml", "--shard", &format!("{k}/3")]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    dir
}

fn part(k: usize) -> String {
    format!("out/m.csv.part-{k}-of-3.csv")
}

/// Merges parts 1..=3 with part `k` replaced by `text`; returns the exit code and stderr.
fn merge_with(dir: &Path, k: usize, text: &str) -> (Option<i32>, String) {
    let bad = dir.join("edited.csv");
    std::fs::write(&bad, text).unwrap();
    let mut args: Vec<String> = vec!["merge".into(), "spec.toml".into()];
    for j in 1..=3 {
        args.push(if j == k { "edited.csv".into() } else { part(j) });
    }
    args.extend(["-o".into(), "out/merged.csv".into()]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = dthsim(dir, &a);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn merge_refuses_edited_rows_and_names_file_and_row() {
    let dir = setup("rows");
    // the untouched parts merge to exactly the unsharded CSV
    let o = dthsim(
        &dir,
        &[
            "merge",
            "spec.toml",
            "--shards",
            "3",
            "-o",
            "out/merged.csv",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(dir.join("out/merged.csv")).unwrap(),
        std::fs::read(dir.join("out/m.csv")).unwrap()
    );
    std::fs::remove_file(dir.join("out/merged.csv")).unwrap();

    // 7 cases in 3 shards: part 2 holds cases 2..4, case 3 (13.5 m) on line 4
    let text = std::fs::read_to_string(dir.join(part(2))).unwrap();
    let line4 = text.lines().nth(3).unwrap().to_string();
    assert!(line4.starts_with("3,13.5,"), "{line4}");

    let edited = text.replace(&line4, &line4.replacen("3,13.5,", "3,999.0,", 1));
    let (code, err) = merge_with(&dir, 2, &edited);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("edited.csv") && err.contains("line 4") && err.contains("case 3"),
        "{err}"
    );
    assert!(err.contains("length_m") && err.contains("999.0"), "{err}");

    // a stress set to NaN
    let fields: Vec<&str> = line4.split(',').collect();
    let mut nan = fields.clone();
    nan[5] = "NaN"; // ptp_stress_pa
    let edited = text.replace(&line4, &nan.join(","));
    let (code, err) = merge_with(&dir, 2, &edited);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("edited.csv") && err.contains("line 4") && err.contains("ptp_stress_pa"),
        "{err}"
    );

    // an infinite displacement, a negative amplitude, a swapped frequency
    for (col, value) in [(9, "inf"), (4, "-1.0"), (2, "25")] {
        let mut f = fields.clone();
        f[col] = value;
        let (code, err) = merge_with(&dir, 2, &text.replace(&line4, &f.join(",")));
        assert_eq!(code, Some(2), "column {col} = {value}: {err}");
        assert!(err.contains("line 4"), "{err}");
    }

    // a truncated part (last row lost) and rows out of their shard
    let truncated: String = text.lines().take(3).map(|l| format!("{l}\n")).collect();
    let (code, err) = merge_with(&dir, 2, &truncated);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("edited.csv") && err.contains("truncated"),
        "{err}"
    );
    let p3 = std::fs::read_to_string(dir.join(part(3))).unwrap();
    let moved = format!("{}{}\n", text, p3.lines().nth(2).unwrap());
    let (code, err) = merge_with(&dir, 2, &moved);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("line 5"), "{err}");

    // nothing was written by any refused merge
    assert!(!dir.join("out/merged.csv").exists());
}

#[test]
fn merge_refuses_missing_foreign_and_special_parts() {
    let dir = setup("parts");
    // a missing part (a cancelled array task) is named, with --shards and with a list
    std::fs::rename(dir.join(part(2)), dir.join("held-back.csv")).unwrap();
    let o = dthsim(&dir, &["merge", "spec.toml", "--shards", "3"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&part(2)) && err.contains("shard 2/3"), "{err}");
    let o = dthsim(&dir, &["merge", "spec.toml", &part(1), &part(3)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&part(2)) && err.contains("missing"), "{err}");
    std::fs::rename(dir.join("held-back.csv"), dir.join(part(2))).unwrap();

    // /dev/zero as a part: refused before reading
    let o = dthsim(
        &dir,
        &["merge", "spec.toml", &part(1), "/dev/zero", &part(3)],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("regular file"),
        "{err}"
    );

    // a part far over the size limit (a valid first line, then 10 MB): refused by its size
    let text = std::fs::read_to_string(dir.join(part(2))).unwrap();
    let mut big = text.clone();
    big.push_str(&"9".repeat(10_000_000));
    let (code, err) = merge_with(&dir, 2, &big);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("edited.csv") && err.contains("bytes"), "{err}");

    // a part of another spec (different fingerprint)
    let fp = text.lines().next().unwrap();
    let hex = fp.rsplit(' ').next().unwrap();
    let other = format!("{:016x}", u64::from_str_radix(hex, 16).unwrap() ^ 1);
    let (code, err) = merge_with(&dir, 2, &text.replacen(hex, &other, 1));
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("edited.csv") && err.contains("another spec"),
        "{err}"
    );

    // the output may not be one of the inputs
    let o = dthsim(
        &dir,
        &["merge", "spec.toml", "--shards", "3", "-o", "spec.toml"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(std::fs::read_to_string(dir.join("spec.toml"))
        .unwrap()
        .starts_with("name = \"m\""));
}

/// A special file as the spec is refused before reading (issue 15 item 6), by sweep and merge.
#[test]
fn special_file_as_spec_is_refused() {
    let dir = common::scratch_root();
    for args in [
        &["sweep", "/dev/zero"][..],
        &["sweep", "/dev/zero", "--estimate"][..],
        &["merge", "/dev/zero", "--shards", "2"][..],
    ] {
        let o = dthsim(&dir, args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("/dev/zero") && err.contains("regular file"),
            "{err}"
        );
    }
}

/// `dthsim plan-merge`: the parts of `dthsim plan --shard K/3` merge into exactly the single
/// run's `plan.csv`; a missing part is named; a tampered row (length changed) is refused with
/// its file and line.
#[test]
fn plan_parts_merge_checked_against_the_plan() {
    use std::process::Command;
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = common::scratch_root().join(format!("dthsim-plan-merge-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let src = root.join("scenarios/plans/paper-pipe-6m-rods.toml");
    let text = std::fs::read_to_string(&src)
        .unwrap()
        .replace("counts = [1, 33]", "counts = [1, 5]")
        .replace("f0_step_hz = 0.25", "f0_step_hz = 6.0")
        .replace(
            "\"../string-with-hammer.toml\"",
            &format!(
                "{:?}",
                root.join("scenarios/string-with-hammer.toml")
                    .display()
                    .to_string()
            ),
        );
    let plan = dir.join("p.toml");
    std::fs::write(&plan, text).unwrap();
    let bin = env!("CARGO_BIN_EXE_dthsim");
    let run = |args: &[&str]| Command::new(bin).args(args).output().unwrap();
    let (p, whole, parts) = (plan.to_str().unwrap(), dir.join("whole"), dir.join("parts"));
    assert!(run(&["plan", p, "--out", whole.to_str().unwrap()])
        .status
        .success());
    for k in [1, 3] {
        let o = run(&[
            "plan",
            p,
            "--out",
            parts.to_str().unwrap(),
            "--shard",
            &format!("{k}/3"),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let o = run(&[
        "plan-merge",
        p,
        "--shards",
        "3",
        "--out",
        parts.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("2/3") && !err.contains("1/3"),
        "{err}"
    );
    assert!(run(&[
        "plan",
        p,
        "--out",
        parts.to_str().unwrap(),
        "--shard",
        "2/3"
    ])
    .status
    .success());
    let o = run(&[
        "plan-merge",
        p,
        "--shards",
        "3",
        "--out",
        parts.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(parts.join("plan.csv")).unwrap(),
        std::fs::read_to_string(whole.join("plan.csv")).unwrap()
    );
    // tamper: the length of the first row of part 2
    let part2 = parts.join("plan.part-2-of-3.csv");
    let t = std::fs::read_to_string(&part2).unwrap();
    let mut lines: Vec<String> = t.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[1].split(',').map(String::from).collect();
    f[1] = format!("{}", f[1].parse::<f64>().unwrap() + 1e-9);
    lines[1] = f.join(",");
    std::fs::write(&part2, lines.join("\n") + "\n").unwrap();
    let o = run(&[
        "plan-merge",
        p,
        "--shards",
        "3",
        "--out",
        parts.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("plan.part-2-of-3.csv") && err.contains("line 2"),
        "{err}"
    );
}
