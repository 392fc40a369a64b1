//! The dependency rules of the workspace, read from the sources:
//! - inside every crate, no two modules import each other, directly or
//!   through others (a module using its own ancestors or descendants is
//!   fine: that is how a module and its parts talk);
//! - no building block (the crates in `stages/<folder>/`) depends on the
//!   stage functions (`gesture-stages`) or the pipeline;
//! - in the pipeline, the engine names no stage adapter and no command, and
//!   the stage adapters name no command;
//! - no source file is over 500 lines, tests aside.
//!
//! Between crates, cargo itself refuses a circle.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every crate root of the workspace: (crate folder, root file).
fn crate_roots() -> Vec<(PathBuf, PathBuf)> {
    let ws = workspace();
    let mut dirs = vec![
        ws.join("schemas"),
        ws.join("stages"),
        ws.join("pipeline"),
        ws.join("tests/support"),
    ];
    for e in fs::read_dir(ws.join("stages")).expect("stages/") {
        let p = e.expect("entry").path();
        if p.join("Cargo.toml").is_file() {
            dirs.push(p);
        }
    }
    let mut roots = Vec::new();
    for d in dirs {
        for root in ["src/lib.rs", "src/main.rs"] {
            if d.join(root).is_file() {
                roots.push((d.clone(), d.join(root)));
            }
        }
    }
    roots
}

/// A source file with comments and string literals blanked out (so that
/// doc links and messages are not read as imports).
fn code_of(path: &Path) -> String {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let code = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        let mut in_str = false;
        let mut prev = ' ';
        for c in code.chars() {
            if c == '"' && prev != '\\' && prev != '\'' {
                in_str = !in_str;
                out.push(' ');
            } else {
                out.push(if in_str { ' ' } else { c });
            }
            prev = c;
        }
        out.push('\n');
    }
    out
}

/// Module path -> file, walking `mod name;` declarations from the root.
fn modules(root: &Path) -> BTreeMap<Vec<String>, PathBuf> {
    let mut out = BTreeMap::new();
    let mut todo = vec![(Vec::<String>::new(), root.to_path_buf())];
    while let Some((path, file)) = todo.pop() {
        let code = code_of(&file);
        let is_mod_rs = matches!(
            file.file_name().and_then(|n| n.to_str()),
            Some("mod.rs" | "lib.rs" | "main.rs")
        );
        let dir = if is_mod_rs {
            file.parent().expect("parent").to_path_buf()
        } else {
            file.with_extension("")
        };
        for line in code.lines() {
            let t = line.trim();
            let decl = t
                .strip_prefix("pub mod ")
                .or_else(|| t.strip_prefix("pub(crate) mod "))
                .or_else(|| t.strip_prefix("pub(super) mod "))
                .or_else(|| t.strip_prefix("mod "));
            let Some(name) = decl.and_then(|d| d.strip_suffix(';')) else {
                continue;
            };
            let child = [
                dir.join(format!("{name}.rs")),
                dir.join(name).join("mod.rs"),
            ]
            .into_iter()
            .find(|p| p.is_file())
            .unwrap_or_else(|| panic!("{}: mod {name} has no file", file.display()));
            let mut p = path.clone();
            p.push(name.to_string());
            todo.push((p, child));
        }
        out.insert(path, file);
    }
    out
}

/// The paths a file names: `crate::a::b`, `super::a`, `self::a` (in `use`
/// trees, braces expanded, and in expressions), resolved from module `at`.
fn named_paths(code: &str, at: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let starts = |w: &str| {
            code_at(&bytes, i).starts_with(w)
                && (i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_'))
        };
        if starts("crate::") || starts("super::") || starts("self::") {
            // Read a path, expanding one level of braces at its end.
            let mut j = i;
            while j < bytes.len() && (bytes[j].is_alphanumeric() || "_:".contains(bytes[j])) {
                j += 1;
            }
            let head: String = bytes[i..j].iter().collect();
            let mut tails = vec![String::new()];
            if head.ends_with("::") && j < bytes.len() && bytes[j] == '{' {
                let mut depth = 0;
                let mut k = j;
                while k < bytes.len() {
                    match bytes[k] {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        _ => {}
                    }
                    k += 1;
                }
                let inner: String = bytes[j + 1..k.min(bytes.len())].iter().collect();
                tails = split_top(&inner);
                j = k;
            }
            for tail in tails {
                let full = format!("{head}{tail}");
                if let Some(p) = resolve(&full, at) {
                    out.push(p);
                }
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

fn code_at(chars: &[char], i: usize) -> String {
    chars[i..(i + 8).min(chars.len())].iter().collect()
}

/// Items of a brace group at its top level (`a, b::{c, d}` -> `a`, `b::`).
fn split_top(inner: &str) -> Vec<String> {
    let mut parts = Vec::new();
    let mut depth = 0;
    let mut cur = String::new();
    for c in inner.chars() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(std::mem::take(&mut cur));
                continue;
            }
            _ => {}
        }
        if depth == 0 && c != '}' {
            cur.push(c);
        }
    }
    parts.push(cur);
    parts
        .into_iter()
        .map(|p| {
            p.split_whitespace()
                .next()
                .unwrap_or("")
                .trim_end_matches('{')
                .to_string()
        })
        .filter(|p| !p.is_empty())
        .collect()
}

/// `crate::a::b` / `super::a` / `self::a` from module `at`, as segments from the root.
fn resolve(path: &str, at: &[String]) -> Option<Vec<String>> {
    let mut segs = path.split("::").filter(|s| !s.is_empty());
    let mut base: Vec<String> = match segs.next()? {
        "crate" => Vec::new(),
        "self" => at.to_vec(),
        "super" => at[..at.len().checked_sub(1)?].to_vec(),
        _ => return None,
    };
    for s in segs {
        if s == "super" {
            base.pop();
        } else if s != "self" && s != "*" {
            base.push(s.to_string());
        }
    }
    Some(base)
}

/// The module of `mods` that `path` lands in (its longest module prefix).
fn module_of(path: &[String], mods: &BTreeMap<Vec<String>, PathBuf>) -> Vec<String> {
    (0..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|p| mods.contains_key(p))
        .unwrap_or_default()
}

/// Edges between sibling modules: `a -> b` where a module inside `a` names
/// one inside `b`, `a` and `b` children of the same parent.
fn sibling_edges(mods: &BTreeMap<Vec<String>, PathBuf>) -> BTreeSet<(Vec<String>, Vec<String>)> {
    let mut edges = BTreeSet::new();
    for (at, file) in mods {
        for p in named_paths(&code_of(file), at) {
            let to = module_of(&p, mods);
            let common = at.iter().zip(&to).take_while(|(a, b)| a == b).count();
            if common == at.len() || common == to.len() {
                continue; // an ancestor or a descendant
            }
            edges.insert((at[..=common].to_vec(), to[..=common].to_vec()));
        }
    }
    edges
}

/// A circle in `edges`, if any, as the modules along it.
fn find_circle(edges: &BTreeSet<(Vec<String>, Vec<String>)>) -> Option<Vec<Vec<String>>> {
    let mut next: BTreeMap<&Vec<String>, Vec<&Vec<String>>> = BTreeMap::new();
    for (a, b) in edges {
        next.entry(a).or_default().push(b);
    }
    fn visit<'a>(
        n: &'a Vec<String>,
        next: &BTreeMap<&'a Vec<String>, Vec<&'a Vec<String>>>,
        state: &mut BTreeMap<&'a Vec<String>, u8>,
        stack: &mut Vec<&'a Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        state.insert(n, 1);
        stack.push(n);
        for &m in next.get(n).map_or(&[][..], Vec::as_slice) {
            match state.get(m) {
                Some(1) => {
                    let from = stack.iter().position(|s| *s == m).expect("on stack");
                    return Some(stack[from..].iter().map(|s| (*s).clone()).collect());
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(m, next, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(n, 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in next.keys() {
        if !state.contains_key(n)
            && let Some(c) = visit(n, &next, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

fn show(m: &[String]) -> String {
    if m.is_empty() {
        "(root)".into()
    } else {
        m.join("::")
    }
}

#[test]
fn no_two_modules_of_a_crate_import_each_other() {
    let mut circles = Vec::new();
    for (dir, root) in crate_roots() {
        let mods = modules(&root);
        if let Some(c) = find_circle(&sibling_edges(&mods)) {
            let names: Vec<String> = c.iter().map(|m| show(m)).collect();
            circles.push(format!("{}: {}", dir.display(), names.join(" -> ")));
        }
    }
    assert!(
        circles.is_empty(),
        "module circles:\n{}",
        circles.join("\n")
    );
}

#[test]
fn the_circle_finder_finds_a_circle_through_three_modules() {
    let m = |s: &str| vec![s.to_string()];
    let edges: BTreeSet<_> = [(m("a"), m("b")), (m("b"), m("c")), (m("c"), m("a"))].into();
    assert_eq!(find_circle(&edges).map(|c| c.len()), Some(3));
    let edges: BTreeSet<_> = [(m("a"), m("b")), (m("b"), m("c")), (m("a"), m("c"))].into();
    assert_eq!(find_circle(&edges), None);
}

#[test]
fn paths_in_use_trees_and_expressions_are_read() {
    let at = vec!["x".to_string(), "y".to_string()];
    let code = "use super::{a::B, c};\nlet d = crate::e::f();\nuse self::g::*;\n";
    let got: Vec<String> = named_paths(code, &at)
        .iter()
        .map(|p| p.join("::"))
        .collect();
    assert_eq!(got, ["x::a::B", "x::c", "e::f", "x::y::g"]);
}

#[test]
fn no_building_block_depends_on_the_stages_or_the_pipeline() {
    let ws = workspace();
    let mut bad = Vec::new();
    for e in fs::read_dir(ws.join("stages")).expect("stages/") {
        let manifest = e.expect("entry").path().join("Cargo.toml");
        let Ok(text) = fs::read_to_string(&manifest) else {
            continue;
        };
        for dep in ["gesture-stages", "gesture-pipeline"] {
            if text.lines().any(|l| l.trim_start().starts_with(dep)) {
                bad.push(format!("{} depends on {dep}", manifest.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn the_engine_names_no_stage_adapter_and_no_command() {
    let src = workspace().join("pipeline/src");
    let mods = modules(&src.join("lib.rs"));
    let mut bad = Vec::new();
    for (at, file) in &mods {
        let forbidden: &[&str] = match at.first().map(String::as_str) {
            Some("engine") => &["stages", "commands"],
            Some("stages") => &["commands"],
            _ => &[],
        };
        for p in named_paths(&code_of(file), at) {
            if p.first().is_some_and(|f| forbidden.contains(&f.as_str())) {
                bad.push(format!("{} names {}", file.display(), p.join("::")));
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn no_source_file_is_over_500_lines_tests_aside() {
    let mut long = Vec::new();
    for (dir, root) in crate_roots() {
        for file in modules(&root).values() {
            let name = file.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if name == "tests.rs" || file.components().any(|c| c.as_os_str() == "tests") {
                continue;
            }
            // Inline test modules (from a top-level `#[cfg(test)]` on) are tests.
            let lines = fs::read_to_string(file)
                .expect("source")
                .lines()
                .take_while(|l| !l.starts_with("#[cfg(test)]"))
                .count();
            if lines > 500 {
                long.push(format!("{} ({lines} lines)", file.display()));
            }
        }
        let _ = dir;
    }
    assert!(
        long.is_empty(),
        "files over 500 lines:\n{}",
        long.join("\n")
    );
}
