//! The library's shape, checked over its sources: modules depend on each other one way (no
//! import cycle, between top-level modules or between the files of one module), nothing
//! outside the command line prints or keeps global state, no match over a task or a world
//! has a catch-all arm a new one would fall into, and hand-written intrinsics live in one
//! specialisation file (`src/lanes/avx2.rs`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The library's files as (module path, text), e.g. (["sweep", "ledger"], ...).
fn library() -> Vec<(Vec<String>, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files
        .into_iter()
        .filter_map(|path| {
            let rel = path.strip_prefix(&src).unwrap();
            let mut parts: Vec<String> = rel
                .iter()
                .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
                .collect();
            if parts[0] == "cli" || parts[0] == "main" {
                return None;
            }
            if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
                parts.pop();
            }
            Some((parts, std::fs::read_to_string(&path).unwrap()))
        })
        .collect()
}

/// The code of a file without its `#[cfg(test)]` module and comments.
fn code(text: &str) -> String {
    let body = text.split("#[cfg(test)]").next().unwrap_or("");
    body.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The identifiers that follow each occurrence of `prefix` (e.g. `crate::` → `sweep`).
fn targets(code: &str, prefix: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in code.match_indices(prefix) {
        let before = code[..i].chars().last();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let rest = &code[i + prefix.len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if !name.is_empty() {
            out.insert(name);
        }
    }
    out
}

fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|p| p == node) {
            let mut c = path[at..].to_vec();
            c.push(node.to_string());
            return Some(c);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, graph, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for node in graph.keys() {
        if let Some(c) = visit(node, graph, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn top_level_modules_depend_on_each_other_one_way() {
    let files = library();
    let modules: BTreeSet<String> = files
        .iter()
        .filter_map(|(p, _)| p.first().cloned())
        .collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (path, text) in &files {
        let Some(module) = path.first() else {
            continue;
        };
        for target in targets(&code(text), "crate::") {
            if modules.contains(&target) && &target != module {
                graph.entry(module.clone()).or_default().insert(target);
            }
        }
    }
    assert!(graph.contains_key("report"), "the scan found the modules");
    assert_eq!(
        cycle(&graph),
        None,
        "import cycle between modules: {graph:?}"
    );
}

#[test]
fn the_files_of_each_module_depend_on_each_other_one_way() {
    let files = library();
    let mut graphs: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    let siblings: BTreeSet<(String, String)> = files
        .iter()
        .filter(|(p, _)| p.len() == 2)
        .map(|(p, _)| (p[0].clone(), p[1].clone()))
        .collect();
    for (path, text) in files.iter().filter(|(p, _)| p.len() == 2) {
        let (parent, me) = (&path[0], &path[1]);
        let code = code(text);
        let mut deps = targets(&code, "super::");
        deps.extend(targets(&code, &format!("crate::{parent}::")));
        for dep in deps {
            if &dep != me && siblings.contains(&(parent.clone(), dep.clone())) {
                graphs
                    .entry(parent.clone())
                    .or_default()
                    .entry(me.clone())
                    .or_default()
                    .insert(dep);
            }
        }
    }
    for (parent, graph) in &graphs {
        assert_eq!(
            cycle(graph),
            None,
            "import cycle inside {parent}: {graph:?}"
        );
    }
}

#[test]
fn only_the_command_line_prints_and_nothing_keeps_global_state() {
    for (path, text) in library() {
        let code = code(&text);
        for printer in ["println!", "eprintln!", "print!(", "eprint!(", "dbg!("] {
            assert!(
                !code.contains(printer),
                "src/{}: {printer} outside the command line",
                path.join("/")
            );
        }
        for line in code.lines() {
            let t = line.trim_start();
            let is_static = t.starts_with("static ") || t.starts_with("pub static ");
            assert!(
                !t.contains("static mut")
                    && !(is_static && (t.contains("Atomic") || t.contains("Mutex"))),
                "src/{}: global mutable state: {t}",
                path.join("/")
            );
        }
    }
}

/// Every source file of the crate, the command line and the examples included, as (path,
/// code without tests and comments).
fn every_source() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "examples"] {
        sources(&root.join(dir), &mut files);
    }
    files
        .into_iter()
        .map(|p| {
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            (rel, code(&std::fs::read_to_string(&p).unwrap()))
        })
        .collect()
}

/// The matches of `code` as (scrutinee, top-level arm patterns).
fn matches(code: &str) -> Vec<(String, Vec<String>)> {
    let mut out = Vec::new();
    for (at, _) in code.match_indices("match ") {
        let before = code[..at].chars().last();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let rest = &code[at + "match ".len()..];
        let Some(open) = rest.find('{') else { continue };
        let scrutinee = rest[..open].trim().to_string();
        // The arms: split the block at depth 1 on `=>`, each pattern the text since the last
        // arm's end (a `,` or a `}` at depth 1).
        let body = &rest[open + 1..];
        let (mut depth, mut start, mut arms) = (0i32, 0usize, Vec::new());
        let bytes = body.as_bytes();
        let mut i = 0;
        while i < bytes.len() {
            match bytes[i] {
                b'{' | b'(' | b'[' => depth += 1,
                b'}' | b')' | b']' if depth == 0 => break,
                b'}' | b')' | b']' => {
                    depth -= 1;
                    if depth == 0 && bytes[i] == b'}' {
                        start = i + 1;
                    }
                }
                b',' if depth == 0 => start = i + 1,
                b'=' if depth == 0 && bytes.get(i + 1) == Some(&b'>') => {
                    arms.push(body[start..i].trim().to_string());
                    start = i + 2;
                }
                _ => {}
            }
            i += 1;
        }
        out.push((scrutinee, arms));
    }
    out
}

#[test]
fn every_match_over_the_task_or_the_world_names_each_case() {
    let mut checked = 0;
    for (path, code) in every_source() {
        for (scrutinee, arms) in matches(&code) {
            let lower = scrutinee.to_lowercase();
            // A match on a task's or world's name: every named arm is one.
            let task_name = |a: &String| {
                ["\"gridworld\"", "\"cartpole", "\"chain"]
                    .iter()
                    .any(|name| a.starts_with(name))
            };
            let named: Vec<&String> = arms.iter().filter(|a| a.as_str() != "_").collect();
            let on_names = !named.is_empty() && named.iter().all(|a| task_name(a));
            let over_task = lower.contains("task")
                || lower.contains("world")
                || arms.iter().any(|a| a.contains("Task::"))
                || on_names;
            if !over_task {
                continue;
            }
            checked += 1;
            for arm in &arms {
                let pattern = arm.split(" if ").next().unwrap_or("").trim();
                assert!(
                    pattern != "_" && !pattern.ends_with("| _"),
                    "{path}: `match {scrutinee}` has a catch-all arm `{arm}`: a new task or world would fall into it; name each case (or dispatch through the World trait)"
                );
            }
        }
    }
    assert!(checked > 0, "the scan found the matches over tasks");
}

#[test]
fn hand_intrinsics_live_in_the_one_specialisation_file() {
    let allowed = Path::new("src").join("lanes").join("avx2.rs");
    let mut found = false;
    for (path, code) in every_source() {
        let here = Path::new(&path) == allowed;
        for needle in ["_mm256_", "_mm_", "arch::x86_64", "arch::x86::", "asm!("] {
            if code.contains(needle) {
                assert!(here, "{path}: `{needle}` outside {}", allowed.display());
                found = true;
            }
        }
    }
    assert!(found, "the specialisation file's intrinsics were found");
}
