//! `airship-sim feasibility`: the a-priori check of `t_s` from the command
//! line, its files and its exit codes.

#[test]
fn cli_feasibility_writes_json_and_figures() {
    let dir = crate::temp_dir("feasibility");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_airship-sim"))
        .args([
            "feasibility",
            "scenarios/paper.ron",
            "--count",
            "5",
            "--from-s",
            "10",
            "--to-s",
            "30",
            "--out",
        ])
        .arg(&dir)
        .current_dir(crate::root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("ideal actuators"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("feasibility.json")).unwrap())
            .unwrap();
    assert_eq!(json["cases"].as_array().unwrap().len(), 5);
    assert_eq!(json["cases"][0]["t_s"], 10.0);
    // Parameters by their scenario names, so jq and pandas read them.
    assert_eq!(json["dispersion"][0][0], "m_kg");
    assert_eq!(json["dispersion"][0][1], 0.15);
    for f in ["feasibility.svg", "feasibility.png"] {
        assert!(dir.join(f).metadata().unwrap().len() > 1000, "{f}");
    }
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_airship-sim"))
        .args([
            "feasibility",
            "scenarios/paper.ron",
            "--from-s",
            "-1",
            "--out",
        ])
        .arg(&dir)
        .current_dir(crate::root())
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
