//! The cart-pole and the LQ design against vectors computed outside this project
//! (`tests/fixtures/`, numpy/scipy).

use srl::control::lq::{LqController, LqVariant, LqWeights, design};
use srl::control::run_recovery;
use srl::env::cartpole::{CartPoleParams, CartPoleState, Friction};

struct Row {
    state: [f64; 4],
    force: f64,
    u_raw: Option<f64>,
}

fn read_csv(name: &str) -> Vec<Row> {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut reader = csv::Reader::from_path(&path).expect("fixture exists");
    reader
        .records()
        .map(|r| {
            let r = r.expect("valid row");
            let v = |i: usize| r[i].parse::<f64>().expect("a number");
            Row {
                state: [v(2), v(3), v(4), v(5)],
                force: v(6),
                u_raw: (r.len() > 7).then(|| v(7)),
            }
        })
        .collect()
}

fn assert_close(got: [f64; 4], want: [f64; 4], step: usize, tol: f64) {
    for i in 0..4 {
        assert!(
            (got[i] - want[i]).abs() <= tol,
            "step {step}, component {i}: got {} want {} (diff {:e})",
            got[i],
            want[i],
            (got[i] - want[i]).abs()
        );
    }
}

#[test]
fn open_loop_trajectory_from_hanging_matches_reference_to_1e_10() {
    let rows = read_csv("open_loop_hanging.csv");
    assert_eq!(rows.len(), 501);
    let params = CartPoleParams::default();
    let mut state = CartPoleState::hanging();
    for (k, row) in rows.iter().enumerate() {
        assert_close(state.to_array(), row.state, k, 1e-10);
        if k == 500 {
            break;
        }
        let p = k % 24;
        let force = if !(5..19).contains(&p) {
            10.0
        } else if !(7..17).contains(&p) {
            0.0
        } else {
            -10.0
        };
        assert_eq!(force, row.force, "force pattern at step {k}");
        state = params.step(&state, force);
    }
}

fn lq() -> LqController {
    let params = CartPoleParams::default();
    let d = design(&params, &LqWeights::default()).expect("default design");
    LqController::new(&d, params.force_magnitude)
}

#[test]
fn clamped_lq_from_10_degrees_matches_reference_to_1e_10() {
    let rows = read_csv("lq_clamped_theta10.csv");
    let params = CartPoleParams::default();
    let controller = lq();
    let mut state = CartPoleState::new(0.0, 0.0, 10f64.to_radians(), 0.0);
    for (k, row) in rows.iter().enumerate() {
        assert_close(state.to_array(), row.state, k, 1e-10);
        if k == 500 {
            break;
        }
        let u = controller.command(&state);
        assert!((u - row.u_raw.unwrap()).abs() < 1e-9, "u at step {k}");
        let force = controller.force(&state, LqVariant::Clamped);
        assert!((force - row.force).abs() < 1e-9, "force at step {k}");
        state = params.step(&state, force);
    }
}

#[test]
fn clamped_lq_impulse_trajectory_and_recovery_match_reference() {
    let rows = read_csv("impulse_lq_clamped.csv");
    let params = CartPoleParams::default();
    let controller = lq();
    let mut seen = Vec::new();
    let recovery = run_recovery(
        &params,
        |s| controller.force(s, LqVariant::Clamped),
        |k, s, _| seen.push((k, *s)),
    );
    assert_eq!(seen.len(), 501);
    for (k, s) in &seen {
        assert_close(s.to_array(), rows[*k].state, *k, 1e-10);
    }
    assert!(!recovery.failed);
    assert_eq!(recovery.steps_2deg, Some(73));
    assert_eq!(recovery.steps_5deg, Some(52));
}

#[test]
fn lq_variants_recover_as_spec_reference_says() {
    // docs/method.md §3 reference: unclamped 69 (2°) and 46 (5°); nearest-action never (2°) and 122 (5°).
    let params = CartPoleParams::default();
    let controller = lq();
    let unclamped = run_recovery(
        &params,
        |s| controller.force(s, LqVariant::Unclamped),
        |_, _, _| {},
    );
    assert_eq!(
        (unclamped.steps_2deg, unclamped.steps_5deg),
        (Some(69), Some(46))
    );
    let nearest = run_recovery(
        &params,
        |s| controller.force(s, LqVariant::Nearest),
        |_, _, _| {},
    );
    assert_eq!((nearest.steps_2deg, nearest.steps_5deg), (None, Some(122)));
    assert!(!nearest.failed);
}

fn json() -> serde_json::Value {
    let path = format!(
        "{}/tests/fixtures/lq_default.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn rel_close(got: f64, want: f64, what: &str) {
    let scale = want.abs().max(1e-300);
    assert!(
        (got - want).abs() / scale <= 1e-8 || (got - want).abs() <= 1e-14,
        "{what}: got {got} want {want}"
    );
}

#[test]
fn lq_design_matches_scipy_to_relative_1e_8() {
    let reference = json();
    let params = CartPoleParams::default();
    let d = design(&params, &LqWeights::default()).unwrap();
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    for i in 0..4 {
        rel_close(d.k[i], num(&reference["K"][i]), &format!("K[{i}]"));
        rel_close(d.b_d[i], num(&reference["B_d"][i]), &format!("B_d[{i}]"));
        rel_close(d.b[i], num(&reference["B"][i]), &format!("B[{i}]"));
        rel_close(
            d.weights.q_diag[i],
            num(&reference["Q_diag"][i]),
            &format!("Q[{i}]"),
        );
        for j in 0..4 {
            rel_close(
                d.p[(i, j)],
                num(&reference["P"][i][j]),
                &format!("P[{i}][{j}]"),
            );
            rel_close(
                d.a_d[(i, j)],
                num(&reference["A_d"][i][j]),
                &format!("A_d[{i}][{j}]"),
            );
            rel_close(
                d.a[(i, j)],
                num(&reference["A"][i][j]),
                &format!("A[{i}][{j}]"),
            );
        }
    }
    rel_close(
        d.max_abs_eigenvalue,
        num(&reference["max_abs_eigenvalue"]),
        "max |eig|",
    );
    let mut want: Vec<(f64, f64)> = reference["closed_loop_eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| (num(&z[0]), num(&z[1])))
        .collect();
    want.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
    let mut got = d.closed_loop_eigenvalues.clone();
    got.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
    for (g, w) in got.iter().zip(&want) {
        rel_close(g.0, w.0, "eigenvalue re");
        rel_close(g.1, w.1, "eigenvalue im");
    }
    // The printed reference K, to its 10 decimals.
    let spec_k = [-4.2226090391, -8.3387258061, -69.9610690750, -16.6062803943];
    for (i, want) in spec_k.iter().enumerate() {
        assert!((d.k[i] - want).abs() < 1e-9);
    }
}

#[test]
fn florian_and_barto_agree_exactly_without_friction() {
    let florian = CartPoleParams {
        cart_friction: 0.0,
        pole_friction: 0.0,
        ..CartPoleParams::default()
    };
    let barto = CartPoleParams {
        friction: Friction::Barto,
        ..florian
    };
    let mut a = CartPoleState::new(0.1, -0.3, 2.5, 1.0);
    let mut b = a;
    for k in 0..2000 {
        let force = [10.0, 0.0, -10.0][(k / 7) % 3];
        a = florian.step(&a, force);
        b = barto.step(&b, force);
        assert_eq!(a, b, "step {k}");
    }
}

#[test]
fn barto_friction_differs_from_florian_with_friction() {
    let florian = CartPoleParams::default();
    let barto = CartPoleParams {
        friction: Friction::Barto,
        ..florian
    };
    let s = CartPoleState::new(0.0, 0.5, 0.3, 1.0);
    assert_ne!(florian.step(&s, 10.0), barto.step(&s, 10.0));
}
