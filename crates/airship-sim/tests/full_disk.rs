//! The tests that need a real full disk: a small tmpfs, mounted for each
//! and unmounted after (also on a panic). Where one cannot be mounted (not
//! root, no `mount`), they are reported as ignored, with `SKIPPED` and the
//! reason on stderr: never counted as passed.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use common::{airship_sim, paper_with, s, snapshot, stderr, temp_dir, tree};
use libtest_mimic::{Arguments, Trial};

/// A small tmpfs mounted for one test and unmounted when dropped.
struct Tmpfs {
    dir: PathBuf,
}

impl Tmpfs {
    /// Mounts one of `size` at `dir`, or says why it cannot.
    fn try_mount(dir: &Path, size: &str) -> Result<Tmpfs, String> {
        let uid = Command::new("id").arg("-u").output().ok();
        if uid.is_none_or(|o| String::from_utf8_lossy(&o.stdout).trim() != "0") {
            return Err("needs root to mount a small tmpfs (a real full disk)".into());
        }
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        match Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .output()
        {
            Ok(o) if o.status.success() => Ok(Tmpfs {
                dir: dir.to_path_buf(),
            }),
            Ok(o) => Err(format!("mount -t tmpfs failed: {}", stderr(&o).trim())),
            Err(e) => Err(format!("mount cannot run: {e}")),
        }
    }

    fn mount(dir: &Path, size: &str) -> Tmpfs {
        Tmpfs::try_mount(dir, size).expect("a tmpfs mounts (it did for the probe)")
    }

    fn resize(&self, size: &str) {
        let o = Command::new("mount")
            .args(["-o", &format!("remount,size={size}"), s(&self.dir)])
            .output()
            .unwrap();
        assert!(o.status.success(), "remount: {}", stderr(&o));
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).output();
    }
}

/// Why no tmpfs can be mounted here (`None`: one can), by mounting one.
fn unavailable() -> Option<String> {
    let probe = temp_dir("tmpfs-probe");
    let why = Tmpfs::try_mount(&probe.join("fs"), "64k").err();
    let _ = std::fs::remove_dir_all(&probe);
    why
}

fn main() -> ExitCode {
    let args = Arguments::from_args();
    let why = unavailable();
    let tests: [(&str, fn()); 2] = [
        (
            "a_full_disk_leaves_the_folder_as_it_was",
            a_full_disk_leaves_the_folder_as_it_was,
        ),
        (
            "a_mount_point_can_be_the_output_folder",
            a_mount_point_can_be_the_output_folder,
        ),
    ];
    let trials = tests
        .into_iter()
        .map(|(name, f)| {
            if let Some(w) = &why {
                eprintln!("\nSKIPPED {name}: {w}\n");
            }
            Trial::test(name, move || {
                f();
                Ok(())
            })
            .with_ignored_flag(why.is_some())
        })
        .collect();
    libtest_mimic::run(&args, trials).exit_code()
}

/// 5, 6: on a full disk a run fails without leaving an empty label folder
/// or a partial set of files, and an earlier run in the folder is kept
/// whole. Staging folders of killed runs are removed by the next run.
fn a_full_disk_leaves_the_folder_as_it_was() {
    let dir = temp_dir("disk-full");
    let fs = Tmpfs::mount(&dir.join("fs"), "600k");
    // A small run fits; a long one's traces (about 3 x 2 MB) do not.
    let short = paper_with(&dir, "short", &[("t_end_s: 400.0", "t_end_s: 1.0")]);
    let long = paper_with(&dir, "long", &[("t_end_s: 400.0", "t_end_s: 200.0")]);
    let out = fs.dir.join("out");
    let o = airship_sim(&["run", s(&short), "--out", s(&out), "--no-plots"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = snapshot(&out);
    // A killed run's staging folder, inside the folder it was claiming.
    let stale = out.join(".run-4000000");
    std::fs::create_dir_all(stale.join("ntsmc")).unwrap();
    std::fs::write(stale.join("ntsmc/trace.csv"), "t_s\n").unwrap();

    let o = airship_sim(&["run", s(&long), "--out", s(&out), "--no-plots", "--replace"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("No space left on device"),
        "{}",
        stderr(&o)
    );
    // The earlier run is intact, and the failed run left nothing (not
    // even its staging folder; the dead run's is gone too).
    assert!(snapshot(&out) == before, "the earlier run changed");
    let left: Vec<String> = std::fs::read_dir(&fs.dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["out"], "{left:?}");

    // Space is back: the run lands whole.
    fs.resize("64m");
    let o = airship_sim(&["run", s(&long), "--out", s(&out), "--no-plots", "--replace"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let trace = std::fs::read_to_string(out.join("ntsmc/trace.csv")).unwrap();
    assert_eq!(trace.lines().count(), 1 + 4001);
}

/// 5: a mount point (a container's volume, a scratch disk) can be the
/// output folder: the staging folder lives inside it, so nothing is renamed
/// across file systems, and the folder itself is never replaced.
fn a_mount_point_can_be_the_output_folder() {
    let dir = temp_dir("mount-point");
    let fs = Tmpfs::mount(&dir.join("vol"), "64m");
    let short = paper_with(&dir, "short", &[("t_end_s: 400.0", "t_end_s: 1.0")]);
    let other = paper_with(&dir, "other", &[("t_end_s: 400.0", "t_end_s: 2.0")]);
    for (f, extra) in [(&short, None), (&short, None), (&other, Some("--replace"))] {
        let mut args = vec!["run", s(f), "--out", s(&fs.dir), "--no-plots"];
        args.extend(extra);
        let o = airship_sim(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let summary = std::fs::read_to_string(fs.dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"t_end_s\": 2.0"), "the last run's files");
    assert_eq!(tree(&fs.dir).len(), 4, "{:?}", tree(&fs.dir));
}
