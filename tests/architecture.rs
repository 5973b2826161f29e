//! The simulator core's shape, read from its sources (`core/src`):
//! - no import circle among its modules, file by file: a module that uses
//!   another never is used by it, through any chain (a child using its
//!   parent's items counts, a parent declaring its children does not);
//! - the force pipeline's stages (`forces::reference`, `forces::paper`,
//!   `forces::fused` and its files) never use one another: each reads only
//!   the pipeline's shared files (records, sums, work rates, the paper's
//!   contact) and the rest of the core.
//!
//! That the core builds without the harness is the compiler's to enforce:
//! `core/Cargo.toml` does not depend on `granudem`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// A file's module path from the crate root (`forces::fused::lanes`; the
/// root is empty).
fn module_of(root: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root).unwrap().with_extension("");
    let mut m: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    if matches!(m.last().map(String::as_str), Some("mod" | "lib")) {
        m.pop();
    }
    m
}

/// The code of a file without comments and without its unit tests (the
/// `#[cfg(test)] mod tests` at its end).
fn code(src: &str) -> String {
    let src = match src.find("#[cfg(test)]\nmod tests") {
        Some(k) => &src[..k],
        None => src,
    };
    src.lines()
        .map(|l| match l.find("//") {
            Some(k) => &l[..k],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paths a module's code names: `crate::a::b`, `super::a`, `self::a`,
/// a child's `child::a`, with `use` groups `{a, b::c}` expanded, each as
/// an absolute module path.
fn paths(module: &[String], code: &str, children: &BTreeSet<String>) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let chars: Vec<char> = code.chars().collect();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut k = 0;
    while k < chars.len() {
        if !ident(chars[k]) || (k > 0 && (ident(chars[k - 1]) || chars[k - 1] == ':')) {
            k += 1;
            continue;
        }
        // A path starting here: segments separated by `::`, maybe a group.
        let start = k;
        let mut segs: Vec<String> = Vec::new();
        let mut j = k;
        loop {
            let s = j;
            while j < chars.len() && ident(chars[j]) {
                j += 1;
            }
            segs.push(chars[s..j].iter().collect());
            if j + 1 < chars.len() && chars[j] == ':' && chars[j + 1] == ':' {
                j += 2;
                while j < chars.len() && chars[j].is_whitespace() {
                    j += 1;
                }
                if j < chars.len() && chars[j] == '{' {
                    // A group: each of its entries continues the path.
                    let mut depth = 0;
                    let mut e = j;
                    while e < chars.len() {
                        match chars[e] {
                            '{' => depth += 1,
                            '}' => {
                                depth -= 1;
                                if depth == 0 {
                                    break;
                                }
                            }
                            _ => {}
                        }
                        e += 1;
                    }
                    let inner: String = chars[j + 1..e].iter().collect();
                    let mut level = 0;
                    let mut entry = String::new();
                    let mut entries = Vec::new();
                    for c in inner.chars() {
                        match c {
                            '{' => level += 1,
                            '}' => level -= 1,
                            ',' if level == 0 => {
                                entries.push(std::mem::take(&mut entry));
                                continue;
                            }
                            _ => {}
                        }
                        entry.push(c);
                    }
                    entries.push(entry);
                    for en in entries {
                        let first: String = en.trim().split("::").next().unwrap_or("").trim().to_string();
                        if !first.is_empty() && first != "self" {
                            let mut p = segs.clone();
                            p.extend(en.trim().split("::").map(|s| s.trim().to_string()));
                            out.push(p);
                        } else if first == "self" {
                            out.push(segs.clone());
                        }
                    }
                    j = e;
                    break;
                }
                if j < chars.len() && ident(chars[j]) {
                    continue;
                }
            }
            break;
        }
        if segs.len() > 1 {
            out.push(segs);
        }
        k = j.max(start + 1);
    }
    // Make each absolute.
    out.into_iter()
        .filter_map(|p| {
            let head = p[0].as_str();
            let mut abs: Vec<String> = match head {
                "crate" => vec![],
                "super" => module[..module.len().saturating_sub(1)].to_vec(),
                "self" => module.to_vec(),
                h if children.contains(h) => {
                    let mut m = module.to_vec();
                    m.push(h.to_string());
                    return Some(m.into_iter().chain(p[1..].iter().cloned()).collect());
                }
                _ => return None,
            };
            let mut rest = &p[1..];
            while rest.first().is_some_and(|s| s == "super") {
                abs.pop();
                rest = &rest[1..];
            }
            abs.extend(rest.iter().cloned());
            Some(abs)
        })
        .collect()
}

/// The module graph of the core: each file's module and the modules it
/// uses (the longest known module prefix of each path it names).
fn graph() -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("core/src");
    let mut list = Vec::new();
    files(&root, &mut list);
    let modules: BTreeSet<Vec<String>> = list.iter().map(|f| module_of(&root, f)).collect();
    let mut g = BTreeMap::new();
    for f in &list {
        let m = module_of(&root, f);
        let c = code(&std::fs::read_to_string(f).unwrap());
        let children: BTreeSet<String> = modules
            .iter()
            .filter(|x| x.len() == m.len() + 1 && x.starts_with(&m))
            .map(|x| x.last().unwrap().clone())
            .collect();
        let mut deps = BTreeSet::new();
        for p in paths(&m, &c.replace("$crate", "crate"), &children) {
            let target = (0..=p.len())
                .rev()
                .map(|n| p[..n].to_vec())
                .find(|q| modules.contains(q))
                .unwrap();
            if target != m {
                deps.insert(target);
            }
        }
        g.insert(m, deps);
    }
    g
}

fn name(m: &[String]) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

/// The strongly connected components of more than one module (Tarjan).
fn circles(g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        index: BTreeMap<&'a Vec<String>, usize>,
        low: BTreeMap<&'a Vec<String>, usize>,
        stack: Vec<&'a Vec<String>>,
        on: BTreeSet<&'a Vec<String>>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a Vec<String>) {
        let k = t.index.len();
        t.index.insert(v, k);
        t.low.insert(v, k);
        t.stack.push(v);
        t.on.insert(v);
        for w in &t.g[v] {
            if !t.index.contains_key(w) {
                visit(t, w);
                let l = t.low[w].min(t.low[v]);
                t.low.insert(v, l);
            } else if t.on.contains(w) {
                let l = t.index[w].min(t.low[v]);
                t.low.insert(v, l);
            }
        }
        if t.low[v] == t.index[v] {
            let mut c = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(w);
                c.push(name(w));
                if w == v {
                    break;
                }
            }
            if c.len() > 1 {
                c.sort();
                t.out.push(c);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: vec![],
        on: BTreeSet::new(),
        out: vec![],
    };
    for v in g.keys() {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

#[test]
fn the_core_has_no_import_circle() {
    let g = graph();
    assert!(g.len() > 20, "the core's modules were found: {}", g.len());
    // The reader sees the edges it must: the force pipeline's dispatch uses
    // its stages, a stage its shared records.
    let m = |s: &str| s.split("::").map(String::from).collect::<Vec<_>>();
    assert!(g[&m("forces")].contains(&m("forces::fused")));
    assert!(g[&m("forces::paper")].contains(&m("forces::records")));
    assert!(g[&m("step")].contains(&m("forces")));
    let c = circles(&g);
    let show: Vec<String> = c
        .iter()
        .map(|c| {
            let edges: Vec<String> = c
                .iter()
                .map(|a| {
                    let to: Vec<String> = g[&m(a)].iter().map(|x| name(x)).filter(|x| c.contains(x)).collect();
                    format!("{a} -> {}", to.join(", "))
                })
                .collect();
            edges.join("; ")
        })
        .collect();
    assert!(c.is_empty(), "import circles in the core: {show:#?}");
}

#[test]
fn the_force_stages_never_use_one_another() {
    let g = graph();
    let stage = |m: &Vec<String>| -> Option<String> {
        match m.as_slice() {
            [f, s, ..] if f == "forces" && ["reference", "paper", "fused"].contains(&s.as_str()) => Some(s.clone()),
            _ => None,
        }
    };
    let mut crossings = Vec::new();
    for (a, deps) in &g {
        let Some(sa) = stage(a) else { continue };
        for b in deps {
            if let Some(sb) = stage(b) {
                if sb != sa {
                    crossings.push(format!("{} -> {}", name(a), name(b)));
                }
            }
        }
    }
    assert!(
        g.keys().filter(|m| stage(m).is_some()).count() >= 3,
        "the stages were found"
    );
    assert!(crossings.is_empty(), "stages using one another: {crossings:?}");
}
