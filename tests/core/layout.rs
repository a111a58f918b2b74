//! The folders of `src/` use each other only as `docs/design.md` allows ("Which folder
//! may use which"), and never in a cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The folder (`math/`) or top-level file (`mapping.rs`) a path of `src/` belongs to.
fn unit_of(rel: &Path) -> String {
    let mut parts = rel.components();
    let first = parts
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy()
        .to_string();
    if parts.next().is_some() {
        format!("{first}/")
    } else {
        first
    }
}

/// The unit that `crate::NAME` names.
fn unit_named(name: &str) -> String {
    if Path::new(ROOT).join("src").join(name).is_dir() {
        format!("{name}/")
    } else {
        format!("{name}.rs")
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// `crate::NAME` of every code line before the file's unit-test module.
fn crate_uses(text: &str) -> Vec<(usize, String)> {
    let mut uses = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]")
            && lines
                .get(i + 1)
                .is_some_and(|next| next.trim_start().starts_with("mod "))
        {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        let code = match t.find("//") {
            Some(c) => &t[..c],
            None => t,
        };
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            rest = &rest[at + "crate::".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                uses.push((i + 1, name));
            }
        }
    }
    uses
}

/// The design document's table: unit → the units it may use.
fn allowed() -> BTreeMap<String, BTreeSet<String>> {
    let text = std::fs::read_to_string(Path::new(ROOT).join("docs/design.md")).unwrap();
    let section = text
        .split("## Which folder may use which")
        .nth(1)
        .expect("docs/design.md has a section 'Which folder may use which'");
    let section = section.split("\n## ").next().unwrap();
    let mut table = BTreeMap::new();
    for line in section.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split('|').collect();
        let names = |cell: &str| -> Vec<String> {
            cell.split('`')
                .skip(1)
                .step_by(2)
                .map(str::to_string)
                .collect()
        };
        let unit = names(cells[1]).remove(0);
        table.insert(unit, names(cells[2]).into_iter().collect());
    }
    table
}

#[test]
fn folders_use_only_what_the_design_allows_and_never_in_a_cycle() {
    let table = allowed();
    assert!(table.len() >= 10, "the table in docs/design.md: {table:?}");
    let src = Path::new(ROOT).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut wrong = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        let unit = unit_of(rel);
        if matches!(unit.as_str(), "lib.rs" | "main.rs" | "cli/") {
            continue;
        }
        let Some(may) = table.get(&unit) else {
            wrong.push(format!("src/{unit} is not in docs/design.md's table"));
            continue;
        };
        let text = std::fs::read_to_string(file).unwrap();
        for (line, name) in crate_uses(&text) {
            let used = unit_named(&name);
            if used == unit {
                continue;
            }
            graph.entry(unit.clone()).or_default().insert(used.clone());
            if !may.contains(&used) {
                wrong.push(format!(
                    "src/{}:{line} uses crate::{name} ({used}), which {unit} may not",
                    rel.display()
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // No cycles, whatever the table says.
    fn visit(
        u: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) {
        if let Some(at) = path.iter().position(|p| p == u) {
            panic!("cycle: {} -> {u}", path[at..].join(" -> "));
        }
        if done.contains(u) {
            return;
        }
        path.push(u.to_string());
        for v in graph.get(u).into_iter().flatten() {
            visit(v, graph, path, done);
        }
        path.pop();
        done.insert(u.to_string());
    }
    let mut done = BTreeSet::new();
    for u in graph.keys() {
        visit(u, &graph, &mut Vec::new(), &mut done);
    }
    // Nothing is named `core` (it shadows the core crate).
    for file in &files {
        let stem = file.file_stem().unwrap().to_string_lossy();
        assert_ne!(stem, "core", "{} shadows the core crate", file.display());
    }
}

#[test]
fn the_checker_sees_uses_and_skips_comments_and_unit_tests() {
    let text = "use crate::model::hand::HandModel;\n// crate::ros in a comment\nlet x = crate::math::frames::skew(&v); // crate::plot\n#[cfg(test)]\nmod tests {\n    use crate::formats::builtin;\n}\n";
    let names: Vec<String> = crate_uses(text).into_iter().map(|(_, n)| n).collect();
    assert_eq!(names, ["model", "math"]);
}
