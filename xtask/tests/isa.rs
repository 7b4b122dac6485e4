//! The AVX2 and the baseline copies of the lock-step loop give the same
//! bytes: a Monte Carlo batch run both ways, compared file by file.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn batch(scenario: &Path, out: &Path, isa: Option<&str>) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_xtask"));
    cmd.current_dir(root()).args([
        "montecarlo",
        "--scenario",
        &scenario.display().to_string(),
        "--samples",
        "10",
        "--out",
        &out.display().to_string(),
        "--jobs",
        "2",
    ]);
    match isa {
        Some(v) => cmd.env(closed_loop::ISA_ENV, v),
        None => cmd.env_remove(closed_loop::ISA_ENV),
    };
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "xtask montecarlo failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn main() -> std::process::ExitCode {
    // Without AVX2 both runs take the baseline copy: comparing them would
    // compare the baseline with itself and prove nothing.
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    let skip = (!avx2)
        .then(|| "this CPU has no AVX2, so there is only the baseline copy to run".to_string());
    test_support::run_trial(
        "both_copies_of_the_lockstep_loop_give_the_same_bytes",
        skip,
        both_copies_of_the_lockstep_loop_give_the_same_bytes,
    )
}

fn both_copies_of_the_lockstep_loop_give_the_same_bytes() {
    let dir = std::env::temp_dir().join(format!("airship-isa-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // The paper's scenario over 12 s: the NTSMC diverges on some samples
    // within it, the TS-NTSMC converges on none yet.
    let text = std::fs::read_to_string(root().join("scenarios/paper.ron")).unwrap();
    let short = text.replace("t_end_s: 400.0", "t_end_s: 12.0");
    assert_ne!(short, text, "the horizon was found");
    let scenario = dir.join("short.ron");
    std::fs::write(&scenario, short).unwrap();
    let (fast, base) = (dir.join("fast"), dir.join("baseline"));
    batch(&scenario, &fast, None);
    batch(&scenario, &base, Some("baseline"));

    for file in ["samples.csv", "summary.json"] {
        let a = std::fs::read(fast.join(file)).unwrap();
        let b = std::fs::read(base.join(file)).unwrap();
        assert!(
            a == b,
            "{file} differs between the AVX2 and the baseline loop"
        );
    }
    let csv = std::fs::read_to_string(fast.join("samples.csv")).unwrap();
    assert!(
        csv.contains("diverged"),
        "the comparison covers retired lanes"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
