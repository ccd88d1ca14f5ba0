//! The `lq`, `rollout` and `train` commands, driven through the real binary.

mod common;

use common::{Run, predicate, srl};

fn fixture(name: &str) -> String {
    format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn parse_rows(csv_text: &str) -> Vec<Vec<f64>> {
    let mut reader = csv::Reader::from_reader(csv_text.as_bytes());
    reader
        .records()
        .map(|r| {
            r.unwrap()
                .iter()
                .map(|v| v.parse::<f64>().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn lq_json_has_the_documented_keys_and_the_reference_gain() {
    let out = srl().args(["lq", "--json"]).output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "A_d",
        "B_d",
        "Q_diag",
        "R",
        "K",
        "P",
        "closed_loop_eigenvalues",
        "max_abs_eigenvalue",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("lq_default.json")).unwrap())
            .unwrap();
    for i in 0..4 {
        let got = v["K"][i].as_f64().unwrap();
        let want = reference["K"][i].as_f64().unwrap();
        assert!(
            (got - want).abs() <= 1e-8 * want.abs(),
            "K[{i}] {got} vs {want}"
        );
    }
    assert_eq!(v["closed_loop_eigenvalues"].as_array().unwrap().len(), 4);
    assert_eq!(v["closed_loop_eigenvalues"][0].as_array().unwrap().len(), 2);
}

#[test]
fn lq_text_prints_the_gain() {
    let out = srl()
        .arg("lq")
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let text = String::from_utf8(out).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("K = ["))
        .expect("a K line");
    let inside = &line[5..line.find(']').unwrap()];
    let k: Vec<f64> = inside
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect();
    // docs/method.md §3 reference, to its printed 10 decimals.
    let spec_k = [-4.2226090391, -8.3387258061, -69.9610690750, -16.6062803943];
    for i in 0..4 {
        assert!((k[i] - spec_k[i]).abs() <= 2e-10, "K[{i}] = {}", k[i]);
    }
}

#[test]
fn lq_rejects_weights_that_are_not_positive_definite_with_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("bad.toml");
    std::fs::write(&spec, "[lq]\nq_diag = [1, 1, -3, 1]\nr = 0\n").unwrap();
    srl()
        .args(["lq", "--spec"])
        .arg(&spec)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "bad.toml:2:17: lq.q_diag: -3 is negative",
        ))
        .stderr(predicate::str::contains(
            "bad.toml:3:5: lq.r: 0 must be > 0",
        ));
}

#[test]
fn open_loop_rollout_reproduces_the_reference_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("open.csv");
    srl()
        .args([
            "rollout",
            "--controller",
            "open-loop",
            "--forces",
            &fixture("open_loop_forces.txt"),
            "--init",
            "0,0,3.141592653589793,0",
            "--steps",
            "500",
            "--out",
        ])
        .arg(&out)
        .assert()
        .success();
    let got_text = std::fs::read_to_string(&out).unwrap();
    assert!(got_text.starts_with("step,t,x,x_dot,theta,theta_dot,force\n"));
    let got = parse_rows(&got_text);
    let want = parse_rows(&std::fs::read_to_string(fixture("open_loop_hanging.csv")).unwrap());
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        for c in 0..6 {
            assert!(
                (g[c] - w[c]).abs() <= 1e-10,
                "row {k} column {c}: {} vs {}",
                g[c],
                w[c]
            );
        }
        assert!(
            g[6] == w[6] || (g[6].is_nan() && w[6].is_nan()),
            "force at row {k}"
        );
    }
}

#[test]
fn clamped_lq_rollout_of_the_impulse_prints_the_reference_recovery() {
    let assert = srl()
        .args([
            "rollout",
            "--controller",
            "lq-clamped",
            "--init",
            "0,0,0,1.3089969389957472",
            "--steps",
            "500",
        ])
        .assert()
        .success()
        .stderr(predicate::str::contains("2 deg: 73, 5 deg: 52"));
    let got = parse_rows(&String::from_utf8(assert.get_output().stdout.clone()).unwrap());
    let want = parse_rows(&std::fs::read_to_string(fixture("impulse_lq_clamped.csv")).unwrap());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        for c in 0..6 {
            assert!((g[c] - w[c]).abs() <= 1e-10, "row {k} column {c}");
        }
        if k < 500 {
            assert!((g[7] - w[7]).abs() <= 1e-9, "u_lq_raw at row {k}");
        }
    }
}

#[test]
fn rollout_reports_bad_arguments_without_panicking() {
    srl()
        .args([
            "rollout",
            "--controller",
            "lq",
            "--init",
            "0,0,0",
            "--steps",
            "5",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("four numbers"));
    srl()
        .args([
            "rollout",
            "--controller",
            "open-loop",
            "--init",
            "0,0,0,0",
            "--steps",
            "5",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("needs --forces"));
    let dir = tempfile::tempdir().unwrap();
    let forces = dir.path().join("f.txt");
    std::fs::write(&forces, "10\n-10\n  ten\n").unwrap();
    srl()
        .args([
            "rollout",
            "--controller",
            "open-loop",
            "--init",
            "0,0,0,0",
            "--steps",
            "3",
            "--forces",
        ])
        .arg(&forces)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "f.txt:3:3: \"ten\" is not a force",
        ));
}

#[test]
fn train_prints_episodes_then_metrics_and_is_deterministic() {
    let run = || {
        srl()
            .args([
                "train",
                "--seed",
                "5",
                "--episodes",
                "80",
                "--supervisor-fraction",
                "1",
                "--waypoints",
                "paper",
            ])
            .assert()
            .success()
            .get_output()
            .clone()
    };
    let a = run();
    assert_eq!(a.stdout, run().stdout);
    let text = String::from_utf8(a.stdout).unwrap();
    // Standard output is the table alone: a CSV reader takes it as it is.
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    assert_eq!(
        reader.headers().unwrap(),
        vec!["episode", "steps", "return", "eval_length"]
    );
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 80);
    assert_eq!((&rows[0][0], &rows[79][0]), ("1", "80"));
    // What the run was and found goes to standard error.
    let stderr = String::from_utf8(a.stderr).unwrap();
    assert!(
        stderr.starts_with("# srl train: task gridworld"),
        "{stderr}"
    );
    assert!(stderr.contains("# optimal_length: 22"));
    assert!(stderr.contains("# e_conv: "));
}

#[test]
fn train_rejects_out_of_range_values() {
    srl()
        .args(["train", "--epsilon", "1.5"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "--epsilon 1.5: agent.epsilon: 1.5 is outside [0, 1]",
        ));
    srl()
        .args(["train", "--waypoints", "nope"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "--waypoints nope: gridworld.waypoints: unknown waypoint set \"nope\"",
        ));
    srl()
        .args([
            "train",
            "--task",
            "cartpole-swingup",
            "--waypoints",
            "paper",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "--waypoints paper: gridworld.waypoints: waypoints only apply",
        ));
}

#[test]
fn train_cartpole_reports_recovery() {
    srl()
        .args([
            "train",
            "--task",
            "cartpole-balance",
            "--episodes",
            "20",
            "--supervisor-fraction",
            "1",
        ])
        .assert()
        .success()
        .stdout(predicate::str::starts_with(
            "episode,steps,return,steps_upright,longest_upright,eval_score\n",
        ))
        .stderr(predicate::str::contains("# recovery_2deg: "))
        .stderr(predicate::str::contains("# catch_steps: "))
        .stderr(predicate::str::contains("# tolerance_pos: "))
        .stderr(predicate::str::contains("# impulse_failed: "));
}

#[test]
fn every_subcommand_has_help() {
    let commands = srl::cli::subcommand_names();
    assert!(commands.len() > 10, "{commands:?}");
    for cmd in commands.iter().filter(|c| *c != "help") {
        srl()
            .args([cmd, "--help"])
            .assert()
            .success()
            .stdout(predicate::str::contains("Usage"));
    }
}

#[test]
fn train_reproduces_a_sweep_run_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    let spec = format!("{}/sweeps/smoke.toml", env!("CARGO_MANIFEST_DIR"));
    srl()
        .args(["run", &spec, "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    // Cell 1 is f = 1 with the paper waypoints; replicate 7 is run 27.
    let row: Vec<&str> = runs
        .lines()
        .find(|l| l.starts_with("27,"))
        .unwrap()
        .split(',')
        .collect();
    assert_eq!((row[1], row[6], row[9]), ("1", "1.0", "7"));
    let text = String::from_utf8(
        srl()
            .args([
                "train",
                "--spec",
                &spec,
                "--supervisor-fraction",
                "1",
                "--waypoints",
                "paper",
                "--replicate",
                "7",
            ])
            .assert()
            .success()
            .get_output()
            .stderr
            .clone(),
    )
    .unwrap();
    // runs.csv: ..., waypoints, replicate, seed, episodes, converged, e_conv, e_find, total_steps
    assert!(text.contains(&format!("# e_conv: {}\n", row[13])), "{text}");
    assert!(text.contains(&format!("# e_find: {}\n", row[14])));
    assert!(text.contains(&format!("# total_steps: {}\n", row[15])));
}

#[test]
fn an_lq_design_that_does_not_stabilise_is_refused_at_its_table() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("zero.toml");
    std::fs::write(
        &spec,
        "task = \"cartpole-balance\"\n[lq]\nq_diag = [0, 0, 0, 0]\nr = 1\n",
    )
    .unwrap();
    for cmd in ["lq", "rollout"] {
        let mut c = srl();
        c.args([cmd, "--spec"]).arg(&spec);
        if cmd == "rollout" {
            c.args(["--controller", "lq", "--init", "0,0,0,0", "--steps", "3"]);
        }
        c.assert().code(2).stderr(predicate::str::contains(
            "zero.toml:2:2: LQ design: the LQ gain does not stabilise",
        ));
    }
}
