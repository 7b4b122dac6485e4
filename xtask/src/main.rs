//! `cargo xtask`: project automation (see `docs/architecture.md`).

fn main() -> anyhow::Result<()> {
    let task = std::env::args().nth(1);
    match task.as_deref() {
        None | Some("help") | Some("--help") => {
            println!("cargo xtask <task>\n\ntasks: (none yet)");
            Ok(())
        }
        Some(other) => anyhow::bail!("unknown task `{other}`; run `cargo xtask help`"),
    }
}
