//! `srl-sweep lq`: the LQ design (A_d, B_d, Q, R, P, K, closed-loop eigenvalues).

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::control::LqDesign;
use crate::env::cartpole::CartPoleParams;
use crate::error::Result;
use crate::spec::Section;

/// Arguments of `srl-sweep lq`.
#[derive(Debug, clap::Args)]
pub struct LqArgs {
    /// Spec file (`[cartpole]` and `[lq]` are read).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `srl-sweep lq`.
pub fn lq(args: &LqArgs) -> Result<()> {
    let spec = super::load_spec(
        args.spec.as_deref(),
        &Section::CONTROL,
        &[],
        &crate::world::Worlds::default(),
    )?;
    let d = spec.lq_design()?;
    let rows = |m: &nalgebra::Matrix4<f64>| -> Vec<Vec<f64>> {
        (0..4)
            .map(|i| (0..4).map(|j| m[(i, j)]).collect())
            .collect()
    };
    if args.json {
        let value = serde_json::json!({
            "A": rows(&d.a),
            "B": d.b.iter().copied().collect::<Vec<_>>(),
            "A_d": rows(&d.a_d),
            "B_d": d.b_d.iter().copied().collect::<Vec<_>>(),
            "Q_diag": d.weights.q_diag,
            "R": d.weights.r,
            "K": d.k.iter().copied().collect::<Vec<_>>(),
            "P": rows(&d.p),
            "closed_loop_eigenvalues": d.closed_loop_eigenvalues.iter().map(|z| [z.0, z.1]).collect::<Vec<_>>(),
            "max_abs_eigenvalue": d.max_abs_eigenvalue,
            "dt": spec.cartpole.params.dt,
            "riccati_iterations": d.iterations,
        });
        let mut text = serde_json::to_string_pretty(&value).expect("serialisable");
        text.push('\n');
        return super::write_stdout(text.as_bytes());
    }
    super::write_stdout(format_design(&d, &spec.cartpole.params).as_bytes())
}

fn format_design(d: &LqDesign, p: &CartPoleParams) -> String {
    let mut s = String::new();
    let matrix = |s: &mut String, name: &str, m: &nalgebra::Matrix4<f64>| {
        let _ = writeln!(s, "{name} =");
        for i in 0..4 {
            let _ = writeln!(
                s,
                "  [{:>16.9e} {:>16.9e} {:>16.9e} {:>16.9e}]",
                m[(i, 0)],
                m[(i, 1)],
                m[(i, 2)],
                m[(i, 3)]
            );
        }
    };
    let _ = writeln!(
        s,
        "LQ design about upright, state (x, x_dot, theta, theta_dot), Euler dt = {} s",
        p.dt
    );
    matrix(&mut s, "A_d", &d.a_d);
    let _ = writeln!(s, "B_d = {:?}", d.b_d.iter().collect::<Vec<_>>());
    let _ = writeln!(s, "Q = diag{:?}, R = {}", d.weights.q_diag, d.weights.r);
    matrix(&mut s, "P", &d.p);
    let _ = writeln!(
        s,
        "K = [{:.10}, {:.10}, {:.10}, {:.10}]   (u = -K s)",
        d.k[0], d.k[1], d.k[2], d.k[3]
    );
    let _ = writeln!(s, "closed-loop eigenvalues of A_d - B_d K:");
    for (re, im) in &d.closed_loop_eigenvalues {
        let _ = writeln!(s, "  {re:.12} {im:+.12}i   |z| = {:.12}", re.hypot(*im));
    }
    let _ = writeln!(
        s,
        "max |eigenvalue| = {:.12} (Riccati iterations: {})",
        d.max_abs_eigenvalue, d.iterations
    );
    s
}
