//! Tidy: the architecture invariants of `docs/architecture.md`, checked
//! against every crate's manifest, so the layering cannot drift silently.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The workspace's crates: every folder under `crates/` and `xtask`, read
/// from disk so a new crate cannot escape the check (a fixed list once
/// left `lanes` out, and every dependency on it went unchecked).
fn workspace_crates() -> BTreeSet<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut out: BTreeSet<String> = std::fs::read_dir(root.join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    out.insert("xtask".into());
    out
}

/// Workspace crates named in a manifest's `[dependencies]` (not dev-dependencies).
fn workspace_deps(manifest: &str) -> BTreeSet<String> {
    let crates = workspace_crates();
    let mut in_deps = false;
    let mut out = BTreeSet::new();
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_deps = line == "[dependencies]";
            continue;
        }
        if !in_deps {
            continue;
        }
        let name = line.split(['=', '.', ' ']).next().unwrap_or("").trim();
        if crates.contains(name) {
            out.insert(name.to_string());
        }
    }
    out
}

#[test]
fn the_check_sees_every_crate() {
    let crates = workspace_crates();
    assert!(crates.contains("lanes") && crates.contains("airship-model"));
    // airship-model's dependency on lanes is seen (it is allowed).
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let manifest = std::fs::read_to_string(root.join("crates/airship-model/Cargo.toml")).unwrap();
    assert!(workspace_deps(&manifest).contains("lanes"));
}

#[test]
fn dependencies_point_one_way() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let allowed: BTreeMap<&str, &[&str]> = [
        ("lanes", &[][..]),
        ("airship-model", &["lanes"][..]),
        ("sliding-manifolds", &["lanes"][..]),
        ("plots", &[][..]),
        // For tests only (a dev-dependency): the harness of tests that
        // cannot run everywhere, and the full-disk tests' tmpfs.
        ("test-support", &[][..]),
        ("disturbances", &["airship-model"][..]),
        ("actuators", &["airship-model"][..]),
        ("sensors", &["airship-model", "disturbances"][..]),
        ("controllers", &["airship-model", "sliding-manifolds"][..]),
        // The loop core: the model, the laws, the disturbances, actuators
        // and sensors; no files, formats or plots.
        (
            "closed-loop",
            &[
                "airship-model",
                "disturbances",
                "sensors",
                "actuators",
                "controllers",
            ][..],
        ),
        (
            "sim-runner",
            &[
                "airship-model",
                "sliding-manifolds",
                "disturbances",
                "sensors",
                "actuators",
                "controllers",
                "closed-loop",
                "plots",
            ][..],
        ),
        (
            "montecarlo",
            &[
                "airship-model",
                "sliding-manifolds",
                "disturbances",
                "sensors",
                "controllers",
                "closed-loop",
                "plots",
                "sim-runner",
            ][..],
        ),
        // Feasibility of t_s, both halves: the a-priori check (scenario,
        // regressor, reach) and its verification by batches.
        (
            "feasibility",
            &[
                "actuators",
                "airship-model",
                "closed-loop",
                "controllers",
                "sliding-manifolds",
                "sim-runner",
                "montecarlo",
                "plots",
            ][..],
        ),
        // Real flights: logs, scenarios' airships replayed on them, and the
        // dispersion a fit leaves.
        (
            "identification",
            &[
                "airship-model",
                "actuators",
                "disturbances",
                "closed-loop",
                "sim-runner",
                "plots",
            ][..],
        ),
        // The command line: a door over scenarios, feasibility and
        // identification.
        (
            "airship-sim",
            &["sim-runner", "feasibility", "identification"][..],
        ),
        (
            "tuning",
            &[
                "controllers",
                "closed-loop",
                "sim-runner",
                "montecarlo",
                "plots",
            ][..],
        ),
        // The Python door: over the runner, the batch engine, the tuning
        // and the identification, depended on by nothing.
        (
            "py",
            &[
                "closed-loop",
                "sim-runner",
                "montecarlo",
                "feasibility",
                "tuning",
                "identification",
            ][..],
        ),
        (
            "xtask",
            &[
                "montecarlo",
                "feasibility",
                "tuning",
                "closed-loop",
                "sim-runner",
                "controllers",
            ][..],
        ),
    ]
    .into_iter()
    .collect();
    let mut seen = 0;
    for entry in std::fs::read_dir(root.join("crates")).unwrap() {
        let dir = entry.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let ok = allowed.get(name.as_str()).unwrap_or_else(|| {
            panic!("crate `{name}` is not in docs/architecture.md's map; add it there and here")
        });
        for dep in workspace_deps(&manifest) {
            assert!(
                ok.contains(&dep.as_str()),
                "`{name}` must not depend on `{dep}` (docs/architecture.md)"
            );
        }
        seen += 1;
    }
    let xtask = std::fs::read_to_string(root.join("xtask/Cargo.toml")).unwrap();
    for dep in workspace_deps(&xtask) {
        assert!(
            allowed["xtask"].contains(&dep.as_str()),
            "`xtask` must not depend on `{dep}`"
        );
    }
    assert_eq!(
        seen,
        allowed.len() - 1,
        "every crate under crates/ is checked"
    );
}

/// faer is for statistics over many samples or many residuals, never a
/// step's 6x6 work: the batch's sensitivities and the identification's
/// covariances and condition numbers.
#[test]
fn faer_serves_only_the_statistics() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for entry in std::fs::read_dir(root.join("crates")).unwrap() {
        let dir = entry.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let uses_faer = manifest.lines().any(|l| l.trim_start().starts_with("faer"));
        assert_eq!(
            uses_faer,
            name == "montecarlo" || name == "identification",
            "`{name}`: faer belongs to montecarlo and identification only"
        );
    }
}

/// Every `.rs` file under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target") {
                rust_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn the_only_unsafe_is_the_avx2_dispatch() {
    // The workspace denies `unsafe_code`; one site allows it, to call the
    // AVX2 copy of the lock-step loop after checking the CPU. Any other
    // `unsafe` (or a second one there) must be argued for here first.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for dir in ["crates", "xtask"] {
        rust_files(&root.join(dir), &mut files);
    }
    let mut sites = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            // Spelled at run time, so this file does not match itself.
            let kw = "unsafe";
            let hit = [format!("{kw} {{"), format!("{kw} fn"), format!("{kw} impl")]
                .iter()
                .any(|n| code.contains(n.as_str()));
            if hit {
                let rel = f.strip_prefix(&root).unwrap_or(f).display().to_string();
                sites.push(format!("{rel}:{}", i + 1));
            }
        }
    }
    assert_eq!(sites.len(), 1, "unsafe sites: {sites:?}");
    assert!(
        sites[0].starts_with("crates/closed-loop/src/lockstep.rs:"),
        "{sites:?}"
    );
}

/// Only `closed-loop` composes a closed loop: the crates above it fly
/// through its entries (`fly_samples`, `fly_one`) and never build a loop,
/// a lane plant or a lane law themselves (docs/architecture.md).
#[test]
fn only_closed_loop_composes_a_loop() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for dir in [
        "crates/sim-runner/src",
        "crates/montecarlo/src",
        "crates/feasibility/src",
        "crates/identification/src",
        "crates/tuning/src",
        "crates/airship-sim/src",
        "crates/py/src",
        "xtask/src",
    ] {
        rust_files(&root.join(dir), &mut files);
    }
    let forbidden = [
        "ClosedLoop",
        "run_lanes(",
        "::lanes(",
        "Dynamics::",
        "Controller<",
        "Plant<",
        "time_parts(",
    ];
    let mut hits = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for w in forbidden {
                if code.contains(w) {
                    hits.push(format!("{}:{}: {w}", f.display(), i + 1));
                }
            }
        }
    }
    assert!(
        hits.is_empty(),
        "a crate above closed-loop composes a loop: {hits:#?}"
    );
    // And they do fly through the loop core's entries.
    let sample = std::fs::read_to_string(root.join("crates/montecarlo/src/sample.rs")).unwrap();
    assert!(sample.contains("fly_samples("));
    let compare = std::fs::read_to_string(root.join("crates/sim-runner/src/compare.rs")).unwrap();
    assert!(compare.contains("fly_one("));
}

/// The loop core compiles no file format, table or figure: whoever only
/// wants to fly a law builds none of them (resolved dependency tree, so a
/// crate below cannot bring one in either).
#[test]
fn the_loop_core_builds_no_formats_or_figures() {
    let tree = tree_features(&["-p", "closed-loop", "-e", "normal"]);
    let names: BTreeSet<&str> = tree
        .keys()
        .filter_map(|k| k.split_whitespace().next())
        .collect();
    assert!(
        names.contains("controllers") && names.contains("sensors"),
        "{names:?}"
    );
    for banned in [
        "ron",
        "csv",
        "serde_json",
        "plotters",
        "plots",
        "clap",
        "parquet",
        "arrow",
        "rayon",
        "faer",
        "sim-runner",
    ] {
        assert!(
            !names.contains(banned),
            "closed-loop depends on `{banned}`: {names:?}"
        );
    }
}

/// GitHub's anchor for a heading: lower case, punctuation dropped, spaces
/// to hyphens.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown file's headings (outside code blocks).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.insert(anchor(line.trim_start_matches('#')));
        }
    }
    out
}

/// The targets of a Markdown file's inline links and images, outside code
/// blocks and code spans.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut fenced = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Drop code spans, where `](` is not a link.
        let prose: String = line.split('`').step_by(2).collect::<Vec<_>>().join(" ");
        let mut rest = prose.as_str();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(close) = after.find(')') else { break };
            out.push((i + 1, after[..close].trim().to_string()));
            rest = &after[close..];
        }
    }
    out
}

/// Every relative link and image in the README and docs/ points at a file
/// that exists, and every `#anchor` at a heading of its page: the front
/// door and its pages cannot lead a reader nowhere.
#[test]
fn every_link_in_the_readme_and_docs_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut pages = vec![root.join("README.md")];
    for e in std::fs::read_dir(root.join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            pages.push(p);
        }
    }
    assert!(pages.len() > 5, "{pages:?}");
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for (line, target) in link_targets(&text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (path, frag) = match target.split_once('#') {
                Some((p, f)) => (p, Some(f)),
                None => (target.as_str(), None),
            };
            let file = if path.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(path)
            };
            let at = format!(
                "{}:{line}: ({target})",
                page.strip_prefix(&root).unwrap().display()
            );
            if !file.exists() {
                broken.push(format!("{at}: no such file"));
                continue;
            }
            if let Some(frag) = frag {
                let md = std::fs::read_to_string(&file).unwrap_or_default();
                if !anchors(&md).contains(frag) {
                    broken.push(format!("{at}: no heading with anchor #{frag}"));
                }
            }
        }
    }
    assert!(
        checked > 20,
        "only {checked} links seen: is the parser right?"
    );
    assert!(broken.is_empty(), "broken links: {broken:#?}");
}

#[test]
fn the_link_check_sees_links_and_anchors() {
    let text = "# Memory does not grow, with the batch\n[a](b.md#x) `[no](c)`\n```\n[no](d)\n```\n![i](f.png)";
    let links: Vec<String> = link_targets(text).into_iter().map(|(_, t)| t).collect();
    assert_eq!(links, ["b.md#x", "f.png"]);
    assert!(anchors(text).contains("memory-does-not-grow-with-the-batch"));
}

/// A file's name says its one job: no two source files of the workspace
/// share a name, except the roles every crate has (its `lib.rs` or
/// `main.rs`, its `error.rs`, and `figures.rs` for the figures of what it
/// computes). Two `engine.rs` doing different things once misled readers.
#[test]
fn no_two_modules_share_a_name() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for dir in ["crates", "xtask/src"] {
        rust_files(&root.join(dir), &mut files);
    }
    let mut by_name: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap().display().to_string();
        // Sources only: tests, benches and examples are named by what they test.
        if !rel.contains("/src/") {
            continue;
        }
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        by_name.entry(name).or_default().push(rel);
    }
    assert!(by_name.contains_key("stage.rs"), "{by_name:?}");
    let shared: Vec<_> = by_name
        .iter()
        .filter(|(name, at)| {
            at.len() > 1
                && !["lib.rs", "main.rs", "error.rs", "figures.rs"].contains(&name.as_str())
        })
        .collect();
    assert!(shared.is_empty(), "modules that share a name: {shared:#?}");
}

/// Each package's features in `cargo tree`'s view of `args`.
fn tree_features(args: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "--offline",
            "--locked",
            "--prefix",
            "none",
            "-f",
            "{p} [{f}]",
        ])
        .args(args)
        .current_dir(root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut map: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let (Some(open), Some(close)) = (line.rfind('['), line.rfind(']')) else {
            continue;
        };
        let mut words = line[..open].split_whitespace();
        let (Some(name), Some(version)) = (words.next(), words.next()) else {
            continue;
        };
        map.entry(format!("{name} {version}")).or_default().extend(
            line[open + 1..close]
                .split(',')
                .filter(|f| !f.is_empty())
                .map(String::from),
        );
    }
    map
}

/// maturin builds `crates/py` alone. Where a shared dependency's features
/// differed from the test build's (which its dev-dependencies widen), CI
/// compiled the runner, the batch engine and faer a second time (225 s):
/// `crates/py/Cargo.toml` asks for the same features, and this keeps it so.
#[test]
fn the_python_crate_builds_with_the_test_builds_features() {
    let tests = tree_features(&["--workspace", "-e", "normal,build,dev"]);
    let python = tree_features(&["-p", "airship-smc-py", "-e", "normal,build"]);
    assert!(python.contains_key("sim-runner v0.1.0"), "{python:?}");
    let differ: Vec<String> = python
        .iter()
        .filter_map(|(pkg, f)| {
            let t = tests.get(pkg)?;
            (t != f).then(|| {
                let missing: Vec<_> = t.difference(f).collect();
                format!("{pkg}: add {missing:?} in crates/py/Cargo.toml")
            })
        })
        .collect();
    assert!(differ.is_empty(), "{differ:#?}");
}
