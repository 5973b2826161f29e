//! §S: every file of the bad-input fixture folder is refused with exit code
//! 2 and a message naming the field; instability stops with exit code 3.

use std::process::Command;

fn granudem(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_granudem"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_input_names_the_field_and_exits_2() {
    let dir = format!("{}/tests/fixtures/bad_input", env!("CARGO_MANIFEST_DIR"));
    let expected: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(format!("{dir}/expected.json")).unwrap()).unwrap();
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|f| f.ends_with(".json") && f != "expected.json")
        .collect();
    files.sort();
    assert_eq!(
        files.len(),
        expected.len(),
        "every fixture needs an expected message: {files:?}"
    );
    let out = std::env::temp_dir().join(format!("granudem-bad-input-{}", std::process::id()));
    for f in &files {
        let (code, stderr) = granudem(&["run", &format!("{dir}/{f}"), "--out", out.to_str().unwrap(), "--quiet"]);
        let want = expected[f].as_str().unwrap();
        println!("{f}: exit {code}: {}", stderr.trim());
        assert_eq!(code, 2, "{f}: exit code {code}, stderr: {stderr}");
        assert!(stderr.contains(want), "{f}: message should name `{want}`: {stderr}");
        assert!(!stderr.contains("panicked"), "{f}: panicked: {stderr}");
        assert!(
            !out.join("summary.json").exists(),
            "{f}: wrote a summary for a refused scene"
        );
    }
}

#[test]
fn forced_huge_dt_stops_with_exit_3_and_a_suggestion() {
    let dir = std::env::temp_dir().join(format!("granudem-unstable-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut scene: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{}/experiments/hertz_impact.json", env!("CARGO_MANIFEST_DIR"))).unwrap(),
    )
    .unwrap();
    scene["time"] = serde_json::json!({"dt": 1e-4, "duration": 1e-2, "force_dt": true});
    let path = dir.join("scene.json");
    std::fs::write(&path, scene.to_string()).unwrap();
    let out = dir.join("out");
    let (code, stderr) = granudem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    println!("exit {code}: {}", stderr.trim());
    assert_eq!(code, 3, "stderr: {stderr}");
    for word in ["step", "particle 0", "try dt <="] {
        assert!(stderr.contains(word), "the message should contain `{word}`: {stderr}");
    }
    assert!(
        !out.join("summary.json").exists(),
        "an unstable run must not write a summary"
    );
}

#[test]
fn output_folder_of_the_user_is_never_overwritten() {
    let dir = std::env::temp_dir().join(format!("granudem-user-folder-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("thesis.tex"), "precious").unwrap();
    let scene = format!("{}/experiments/hertz_impact.json", env!("CARGO_MANIFEST_DIR"));
    let (code, stderr) = granudem(&["run", &scene, "--out", dir.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 2, "stderr: {stderr}");
    assert!(stderr.contains("--out"), "{stderr}");
    assert_eq!(std::fs::read_to_string(dir.join("thesis.tex")).unwrap(), "precious");
}
