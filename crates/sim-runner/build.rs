//! Records the commit this crate is built from, for the `code_version` of
//! every summary and batch manifest (`sim_runner::CODE_VERSION`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    let text = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (out.status.success() && !text.is_empty()).then_some(text)
}

fn main() {
    let dir = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let commit =
        git(&dir, &["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=AIRSHIP_SMC_COMMIT={commit}");
    // Rebuild when HEAD moves: the files git keeps it in (only those that
    // exist, or cargo would rerun this script on every build).
    let git_dir = git(&dir, &["rev-parse", "--absolute-git-dir"]).map(PathBuf::from);
    let common = git(
        &dir,
        &["rev-parse", "--path-format=absolute", "--git-common-dir"],
    )
    .map(PathBuf::from);
    let head_ref = git(&dir, &["symbolic-ref", "-q", "HEAD"]);
    let mut watch = Vec::new();
    if let Some(g) = &git_dir {
        watch.push(g.join("HEAD"));
        // Written at every commit, checkout and reset, even when the branch
        // lives in packed-refs and its loose file did not exist before.
        watch.push(g.join("logs").join("HEAD"));
    }
    if let Some(c) = common.as_ref().or(git_dir.as_ref()) {
        watch.push(c.join("packed-refs"));
        if let Some(r) = &head_ref {
            watch.push(c.join(r));
        }
    }
    for p in watch.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    println!("cargo:rerun-if-changed=build.rs");
}
