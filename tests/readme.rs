//! The README's examples, run as written: every ```sh block, in order, in one shell, in a
//! directory holding a copy of `sweeps/` and `examples/`, with this build's `srl-sweep` first on
//! the PATH. (Blocks fenced ```bash are setup or cluster commands and are not run here; the
//! cluster ones are tests/slurm.rs.)

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn sh_blocks(readme: &str) -> Vec<String> {
    let mut blocks = Vec::new();
    let mut current: Option<String> = None;
    for line in readme.lines() {
        match (&mut current, line.trim_end()) {
            (None, "```sh") => current = Some(String::new()),
            (Some(block), "```") => {
                blocks.push(std::mem::take(block));
                current = None;
            }
            (Some(block), text) => {
                block.push_str(text);
                block.push('\n');
            }
            (None, _) => {}
        }
    }
    blocks
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), to.join(entry.file_name())).unwrap();
    }
}

#[test]
fn every_readme_example_runs_as_written() {
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    let blocks = sh_blocks(&readme);
    assert!(blocks.len() >= 3, "the README has its examples");
    let tmp = tempfile::tempdir().unwrap();
    copy_dir(&repo("sweeps"), &tmp.path().join("sweeps"));
    copy_dir(&repo("examples"), &tmp.path().join("examples"));
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_srl-sweep")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    for (i, block) in blocks.iter().enumerate() {
        let out = Command::new("bash")
            .args(["-euo", "pipefail", "-c", block])
            .current_dir(tmp.path())
            .env("PATH", &path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "README sh block {} failed:\n{block}\nstderr:\n{}",
            i + 1,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // What the examples promise.
    let runs = tmp.path().join("runs");
    assert!(runs.join("eps/report.html").exists());
    assert!(runs.join("smoke-vs-8/compare.md").exists());
    let smoke = std::fs::read_to_string(runs.join("smoke/runs.csv")).unwrap();
    assert_eq!(
        smoke.lines().count(),
        1 + 2 * 40,
        "resume added the replicates"
    );
    assert!(runs.join("train.csv").exists());
    // "byte-identical to a fresh sweep of 40".
    let fresh = runs.join("smoke40");
    let status = Command::new(env!("CARGO_BIN_EXE_srl-sweep"))
        .arg(tmp.path().join("sweeps/smoke.toml"))
        .args(["--set", "replicates=40", "--quiet", "--out"])
        .arg(&fresh)
        .status()
        .unwrap();
    assert!(status.success());
    for f in ["runs.csv", "curves.csv", "report.md", "summary.csv"] {
        assert_eq!(
            std::fs::read(runs.join("smoke").join(f)).unwrap(),
            std::fs::read(fresh.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn ci_runs_the_readme_setup_and_test_commands_as_written() {
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    let ci = std::fs::read_to_string(repo(".ci/run")).unwrap();
    let ci_lines: Vec<&str> = ci.lines().map(str::trim).collect();
    let commands: Vec<&str> = readme
        .lines()
        .filter(|l| {
            ["cargo test", "bash scripts/setup.sh", "bash python/test.sh"]
                .iter()
                .any(|c| l.starts_with(c))
        })
        .map(|l| l.split('#').next().unwrap().trim())
        .collect();
    assert_eq!(commands.len(), 3, "the README's setup block: {commands:?}");
    for command in commands {
        assert!(
            ci_lines.contains(&command),
            ".ci/run does not run the README's `{command}`"
        );
    }
}
