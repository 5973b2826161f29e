//! §C/§S: the commands as a user calls them, through the built binary: exit
//! codes, the files each writes, and the `--out` rules (a fresh folder
//! works, granudem's own earlier folder is reused with a note, a foreign
//! non-empty folder is refused and left untouched); exit codes 0, 1 (an I/O
//! failure), 2 (bad input) and 3 (instability: `tests/bad_input.rs`).

use std::path::{Path, PathBuf};
use std::process::Command;

struct Ran {
    code: i32,
    stdout: String,
    stderr: String,
}

fn granudem(args: &[&str]) -> Ran {
    let out = Command::new(env!("CARGO_BIN_EXE_granudem"))
        .args(args)
        .output()
        .expect("the binary runs");
    Ran {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("granudem-commands-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A folder of the user's with a file in it: refused, and left as it was.
fn assert_foreign_folder_refused(args: &[&str], root: &Path) {
    let foreign = root.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "the user's data").unwrap();
    let mut with_out = args.to_vec();
    with_out.extend(["--out", s(&foreign)]);
    let r = granudem(&with_out);
    assert_eq!(
        r.code, 2,
        "{args:?} into a foreign folder: exit {}: {}",
        r.code, r.stderr
    );
    assert!(r.stderr.contains("--out"), "the message names --out: {}", r.stderr);
    let left: Vec<_> = std::fs::read_dir(&foreign)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        left,
        vec![std::ffi::OsString::from("notes.txt")],
        "{args:?} wrote into a foreign folder"
    );
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "the user's data"
    );
}

#[test]
fn fit_works_on_a_fresh_folder_and_reuses_its_own() {
    let root = scratch("fit");
    let curve = root.join("curve.csv");
    // Bauer's law at e0 = 0.9, h_s = 1 GPa, n = 0.3, 12 levels from 10 kPa.
    let mut text = String::from("p_pa,e\n");
    for k in 0..12 {
        let p = 1e4 * 10f64.powf(k as f64 * 3.0 / 11.0);
        text.push_str(&format!("{p},{}\n", 0.9 * (-(3.0 * p / 1e9).powf(0.3)).exp()));
    }
    std::fs::write(&curve, text).unwrap();

    let out = root.join("fresh");
    let r = granudem(&["fit", s(&curve), "--out", s(&out)]);
    assert_eq!(r.code, 0, "fit on a fresh folder: {}", r.stderr);
    assert!(r.stdout.contains("Bauer fit"), "the table is printed: {}", r.stdout);
    let fit: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    let n = fit["n"].as_f64().unwrap();
    let h_s = fit["h_s_pa"].as_f64().unwrap();
    assert!(
        (n - 0.3).abs() < 1e-4 && (h_s / 1e9 - 1.0).abs() < 1e-3,
        "fit.json: n {n}, h_s {h_s}"
    );

    // The same folder again: reused, with a note on standard error.
    let r = granudem(&["fit", s(&curve), "--out", s(&out)]);
    assert_eq!(r.code, 0, "fit into its own folder: {}", r.stderr);
    assert!(r.stderr.contains("replacing earlier granudem output"), "{}", r.stderr);

    assert_foreign_folder_refused(&["fit", s(&curve)], &root);

    // An --out that cannot be made (its parent is a file): an I/O failure, exit 1, naming the path.
    let blocked = root.join("a_file");
    std::fs::write(&blocked, "not a folder").unwrap();
    let r = granudem(&["fit", s(&curve), "--out", s(&blocked.join("out"))]);
    assert_eq!(r.code, 1, "an --out under a file: exit {}: {}", r.code, r.stderr);
    assert!(r.stderr.contains("a_file"), "{}", r.stderr);

    // A bad curve: exit 2 naming the column, nothing written.
    std::fs::write(root.join("bad.csv"), "p_pa,void\n1e4,0.9\n").unwrap();
    let bad_out = root.join("bad_out");
    let r = granudem(&["fit", s(&root.join("bad.csv")), "--out", s(&bad_out)]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("column e"), "{}", r.stderr);
    assert!(!bad_out.exists(), "a refused curve created its output folder");
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn run_writes_its_files_and_keeps_the_out_rules() {
    let root = scratch("run");
    let scene = format!("{}/experiments/billiard.json", env!("CARGO_MANIFEST_DIR"));
    let out = root.join("fresh");
    let r = granudem(&["--threads", "1", "run", &scene, "--out", s(&out)]);
    assert_eq!(r.code, 0, "run: {}", r.stderr);
    for f in ["summary.json", "series.csv", "particles.csv"] {
        assert!(out.join(f).is_file(), "run did not write {f}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(
        summary["timing"]["dt"].as_f64().is_some_and(|dt| dt > 0.0),
        "summary.json timing.dt: {summary}"
    );
    let rows = std::fs::read_to_string(out.join("series.csv")).unwrap().lines().count();
    assert!(rows > 400, "series.csv has {rows} lines for 450 output rows");
    let particles = std::fs::read_to_string(out.join("particles.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(particles, 2, "particles.csv: a header and the one sphere");

    let r = granudem(&["--threads", "1", "run", &scene, "--out", s(&out)]);
    assert_eq!(r.code, 0, "run into its own folder: {}", r.stderr);
    assert!(r.stderr.contains("replacing earlier granudem output"), "{}", r.stderr);

    assert_foreign_folder_refused(&["run", &scene], &root);

    // A tracked particle that does not exist: exit 2 naming output.track.
    let mut bad: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&scene).unwrap()).unwrap();
    bad["output"]["track"] = serde_json::json!([3]);
    let bad_path = root.join("bad_track.json");
    std::fs::write(&bad_path, bad.to_string()).unwrap();
    let r = granudem(&["run", s(&bad_path), "--out", s(&root.join("bt"))]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("output.track") && r.stderr.contains('3'),
        "{}",
        r.stderr
    );

    // A scene that does not exist: exit 2 naming it.
    let r = granudem(&["run", s(&root.join("missing.json")), "--out", s(&root.join("m"))]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("missing.json"), "{}", r.stderr);
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn schema_prints_the_scene_schema() {
    let r = granudem(&["schema"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let schema: serde_json::Value = serde_json::from_str(&r.stdout).expect("schema is JSON");
    let text = schema.to_string();
    for field in ["materials", "contact", "particles", "time", "output"] {
        assert!(text.contains(&format!("\"{field}\"")), "schema lacks {field}");
    }
}

#[test]
fn bad_flags_exit_2() {
    let r = granudem(&["--threads", "0", "schema"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--threads"), "{}", r.stderr);
    let r = granudem(&["no-such-command"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn validate_quick_and_bench_quick_write_their_files() {
    let root = scratch("validate-bench");
    let out = root.join("validate");
    let r = granudem(&["validate", "--quick", "--out", s(&out), "--quiet"]);
    assert_eq!(r.code, 0, "validate --quick: {}", r.stderr);
    let table = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    let mut lines = table.lines();
    assert_eq!(
        lines.next(),
        Some("check,quantity,measured,expected,rel_error,tolerance,pass"),
        "validation.csv header"
    );
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 100, "validation.csv has {} rows", rows.len());
    for row in &rows {
        let verdict = row.rsplit(',').next().unwrap();
        assert!(
            verdict == "true" || verdict == "n/a",
            "exit 0 but a row does not pass: {row}"
        );
    }

    let out = root.join("bench");
    let r = granudem(&["bench", "--quick", "--out", s(&out), "--quiet"]);
    assert_eq!(r.code, 0, "bench --quick: {}", r.stderr);
    for f in ["accuracy_cost.csv", "accuracy_cost.svg", "throughput.csv"] {
        assert!(out.join(f).is_file(), "bench --quick did not write {f}");
    }
    let throughput = std::fs::read_to_string(out.join("throughput.csv")).unwrap();
    assert!(
        throughput.lines().count() >= 2 && throughput.starts_with("scene,"),
        "throughput.csv: {throughput}"
    );
    // The user's `run`, measured through its own path.
    assert!(
        throughput
            .lines()
            .any(|l| l.starts_with("settle_cylinder/run,granudem,4893,1,falling,")),
        "no `run` row: {throughput}"
    );
    // The same `run` with the paper's law, against the peers' Hertz law.
    let paper = throughput
        .lines()
        .find(|l| l.starts_with("settle_cylinder/paper,granudem,4893,1,falling,"))
        .unwrap_or_else(|| panic!("no paper's law row: {throughput}"));
    assert!(
        paper.contains("the paper's law (gamma_n 1.030e6: e = 0.5 at 0.5 m/s") && paper.contains(" LIGGGHTS"),
        "paper's law row: {paper}"
    );
    assert_foreign_folder_refused(&["validate", "--quick"], &root);
    std::fs::remove_dir_all(&root).ok();
}

/// The numbers of the `DataArray` named `name` in a VTK XML document.
fn vtk_array(doc: &str, name: &str) -> Vec<f64> {
    let tag = format!("Name=\"{name}\"");
    let start = doc.find(&tag).unwrap_or_else(|| panic!("no DataArray {name}"));
    let body = &doc[start..];
    let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
    body.split_whitespace().map(|x| x.parse().unwrap()).collect()
}

#[test]
fn run_writes_paraview_files_that_read_back() {
    let root = scratch("vtk");
    let mut scene: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{}/experiments/first_scene.json", env!("CARGO_MANIFEST_DIR"))).unwrap(),
    )
    .unwrap();
    scene["time"]["duration"] = serde_json::json!(0.1);
    scene["output"]["vtk"] = serde_json::json!(0.025);
    let path = root.join("scene.json");
    std::fs::write(&path, scene.to_string()).unwrap();
    let out = root.join("out");
    let r = granudem(&["--threads", "1", "run", s(&path), "--out", s(&out), "--quiet"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    // The collection lists every frame, at t = 0 and every 25 ms to the end.
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    let files: Vec<&str> = pvd
        .lines()
        .filter_map(|l| l.split("file=\"").nth(1)?.split('"').next())
        .collect();
    assert_eq!(files.len(), 5, "frames in particles.pvd: {pvd}");
    assert!(std::fs::read_to_string(out.join("walls.pvd"))
        .unwrap()
        .contains("vtk/walls_000004.vtp"));
    // The last frame is the final state of particles.csv.
    let last = std::fs::read_to_string(out.join(files[4])).unwrap();
    assert!(
        last.contains("NumberOfPoints=\"100\" NumberOfCells=\"100\""),
        "{}",
        &last[..300]
    );
    let position = vtk_array(&last, "position");
    let radius = vtk_array(&last, "radius");
    let velocity = vtk_array(&last, "velocity");
    assert_eq!((position.len(), radius.len(), velocity.len()), (300, 100, 300));
    let csv = std::fs::read_to_string(out.join("particles.csv")).unwrap();
    for (i, line) in csv.lines().skip(1).enumerate() {
        let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        for c in 0..3 {
            assert!(
                (position[3 * i + c] - f[1 + c]).abs() <= 1e-8 * f[1 + c].abs().max(1e-3),
                "particle {i} x{c}"
            );
            assert!(
                (velocity[3 * i + c] - f[4 + c]).abs() <= 1e-8 * f[4 + c].abs().max(1e-6),
                "particle {i} v{c}"
            );
        }
        assert_eq!(radius[i], 0.001, "particle {i} radius");
    }
    // Contact counts: the states add up to the contacts, and the beads touch.
    let contacts = vtk_array(&last, "contacts");
    let by_state: Vec<f64> = ["static_contacts", "rolling_contacts", "sliding_contacts"]
        .iter()
        .map(|n| vtk_array(&last, n).iter().sum())
        .collect();
    assert_eq!(contacts.iter().sum::<f64>(), by_state.iter().sum::<f64>());
    assert!(
        contacts.iter().sum::<f64>() > 100.0,
        "the settled beads touch: {contacts:?}"
    );
    // The walls: the floor (one square) and the side wall (48 quads).
    let walls = std::fs::read_to_string(out.join("vtk/walls_000004.vtp")).unwrap();
    assert!(walls.contains("NumberOfPolys=\"49\""), "{}", &walls[..300]);
    // A bad interval is refused naming the field.
    scene["output"]["vtk"] = serde_json::json!(-1.0);
    std::fs::write(&path, scene.to_string()).unwrap();
    let r = granudem(&["run", s(&path), "--out", s(&root.join("bad"))]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("output.vtk"), "{}", r.stderr);
    std::fs::remove_dir_all(&root).ok();
}
