//! The tests that need a real full disk: a small tmpfs, mounted for each
//! and unmounted after (also on a panic). Where one cannot be mounted (not
//! root, no `mount`), they are reported as ignored, with `SKIPPED` and the
//! reason on stderr: never counted as passed.

mod common;

use std::process::ExitCode;

use common::{airship_sim, paper_with, s, snapshot, stderr, temp_dir, tree};
use test_support::{Tmpfs, run_trials};

fn main() -> ExitCode {
    let why = Tmpfs::unavailable(&temp_dir("tmpfs-probe"));
    run_trials(
        &[
            (
                "a_full_disk_leaves_the_folder_as_it_was",
                a_full_disk_leaves_the_folder_as_it_was,
            ),
            (
                "a_mount_point_can_be_the_output_folder",
                a_mount_point_can_be_the_output_folder,
            ),
        ],
        why,
    )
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
    let out = fs.dir().join("out");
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
    let left: Vec<String> = std::fs::read_dir(fs.dir())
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
        let mut args = vec!["run", s(f), "--out", s(fs.dir()), "--no-plots"];
        args.extend(extra);
        let o = airship_sim(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let summary = std::fs::read_to_string(fs.dir().join("summary.json")).unwrap();
    assert!(summary.contains("\"t_end_s\": 2.0"), "the last run's files");
    assert_eq!(tree(fs.dir()).len(), 4, "{:?}", tree(fs.dir()));
}
