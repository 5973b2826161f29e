//! The inverse calibration (`calibrate --target`) through the binary: bad
//! targets and boxes refused, a simulated curve's parameters recovered with
//! honest intervals, and an out-of-reach target said to be so.

mod common;

use std::path::{Path, PathBuf};

use common::{granudem, read, tiny_fixture, without_last_column};
use serde_json::Value;

fn root(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granudem_inverse_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// The tiny fixture with its sweep replaced (the search box) and a budget.
fn tiny_with(dir: &Path, parameters: Value, inverse: Value) -> String {
    let mut exp: Value = serde_json::from_str(&read(Path::new(&tiny_fixture()))).unwrap();
    exp["sweep"] = serde_json::json!({"design": "one_at_a_time", "parameters": parameters, "seeds": [1]});
    exp["inverse"] = inverse;
    write(dir, "experiment.json", &exp.to_string())
}

#[test]
fn bad_targets_and_boxes_exit_2_naming_the_field() {
    let dir = root("bad");
    let exp = tiny_with(&dir, serde_json::json!({"mu_k": [0.2, 0.3]}), serde_json::json!({}));
    let cases: Vec<(&str, String, &str)> = vec![
        ("no_e.csv", "p_pa,void\n1e5,0.9\n1e6,0.8\n".into(), "no_e.csv column e"),
        (
            "negative.csv",
            "p_pa,e\n1e5,0.9\n-1e6,0.8\n".into(),
            "negative.csv line 3 column p_pa",
        ),
        (
            "repeated.csv",
            "p_pa,e\n1e5,0.9\n1e6,0.8\n1e5,0.85\n".into(),
            "repeated.csv line 4 column p_pa",
        ),
        ("one.csv", "p_pa,e\n1e5,0.9\n".into(), "one.csv (--target)"),
        (
            "outside.csv",
            "p_pa,e\n1e5,0.9\n1e8,0.5\n".into(),
            "outside.csv line 3 column p_pa",
        ),
        (
            "sd.csv",
            "p_pa,e,e_sd\n1e5,0.9,0.01\n1e6,0.8,-1\n".into(),
            "sd.csv line 3 column e_sd",
        ),
        (
            "bauer.json",
            r#"{"e0": 0.9, "h_s_pa": -1, "n": 0.4}"#.into(),
            "bauer.json h_s_pa",
        ),
        ("typo.json", r#"{"e0": 0.9, "hs": 1e9, "n": 0.4}"#.into(), "typo.json"),
    ];
    for (name, text, field) in &cases {
        let t = write(&dir, name, text);
        let out = dir.join(format!("out_{name}"));
        let (code, _, err) = granudem(&["calibrate", &exp, "--target", &t, "--out", out.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(
            err.contains(&format!("`{field}`")),
            "{name}: expected field `{field}` in: {err}"
        );
        assert!(!out.exists(), "{name}: a refused target must leave no folder");
    }
    // Boxes: nothing to search; mu_s below mu_k possible; budget too small.
    let good = write(&dir, "good.csv", "p_pa,e\n1e5,0.9\n1e6,0.8\n1e7,0.7\n");
    let boxes = [
        (
            serde_json::json!({"mu_k": [0.3]}),
            serde_json::json!({}),
            "sweep.parameters",
        ),
        (
            serde_json::json!({"mu_k": [0.2, 0.5], "mu_s": [0.4, 0.6]}),
            serde_json::json!({}),
            "sweep.parameters.mu_s",
        ),
        (
            serde_json::json!({"mu_k": [0.2, 0.3]}),
            serde_json::json!({"simulations": 5}),
            "inverse.simulations",
        ),
        (
            serde_json::json!({"mu_k": [0.2, 0.3]}),
            serde_json::json!({"replicates": 1}),
            "inverse.replicates",
        ),
    ];
    for (k, (params, inverse, field)) in boxes.iter().enumerate() {
        let sub = dir.join(format!("box{k}"));
        std::fs::create_dir_all(&sub).unwrap();
        let e = tiny_with(&sub, params.clone(), inverse.clone());
        let out = sub.join("out");
        let (code, _, err) = granudem(&["calibrate", &e, "--target", &good, "--out", out.to_str().unwrap()]);
        assert_eq!(code, 2, "box {k}: {err}");
        assert!(
            err.contains(&format!("`{field}`")),
            "box {k}: expected `{field}` in: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A void ratio of 0.3 at every pressure is below what monodisperse
/// spheres reach (random close packing is e ≈ 0.56): the search must say
/// the target is out of reach, and which feature of the curve fails. The
/// run is stopped after 4 simulations and resumed: the resumed search takes
/// the same path as an uninterrupted one, simulation for simulation.
#[test]
fn an_unreachable_target_is_said_so_and_a_resumed_search_takes_the_same_path() {
    let dir = root("unreachable");
    let exp = tiny_with(
        &dir,
        serde_json::json!({"mu_k": [0.2, 0.4]}),
        serde_json::json!({"simulations": 11, "initial": 5, "replicates": 3, "void_ratio": "global"}),
    );
    let target = write(&dir, "dense.json", r#"{"e0": 0.3, "h_s_pa": 1e9, "n": 0.5}"#);
    // `calibrate EXPERIMENT --target TARGET --out DIR` and more flags.
    let search = |target: &str, out: &Path, more: &[&str]| {
        let mut args = vec![
            "-q",
            "calibrate",
            &exp,
            "--target",
            target,
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(more);
        granudem(&args)
    };
    let whole = dir.join("whole");
    let (code, out, err) = search(&target, &whole, &[]);
    assert_eq!(code, 0, "{out}{err}");
    let j: Value = serde_json::from_str(&read(&whole.join("inverse.json"))).unwrap();
    assert_eq!(j["reachable"], false, "{j:#}");
    let msg = j["message"].as_str().unwrap();
    assert!(msg.contains("Not reached") && msg.contains("above the target"), "{msg}");
    let misfit = j["misfit_rmse"].as_f64().unwrap();
    let noise = j["noise_rmse"].as_f64().unwrap();
    assert!(misfit > 2.0 * noise, "misfit {misfit} noise {noise}");
    assert!(j["simulations"].as_u64().unwrap() <= 11);
    for f in ["inverse.csv", "inverse.svg", "report.md"] {
        assert!(whole.join(f).exists(), "{f}");
    }

    let parts = dir.join("parts");
    let (code, _, err) = search(&target, &parts, &["--stop-after", "4"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        !parts.join("inverse.json").exists(),
        "a stopped search writes no answer"
    );
    let (code, _, err) = search(&target, &parts, &[]);
    assert_eq!(code, 2, "an existing search needs --resume: {err}");
    let (code, _, err) = search(&target, &parts, &["--resume"]);
    assert_eq!(code, 0, "{err}");
    // Every column but the wall time agrees.
    assert_eq!(
        without_last_column(&parts.join("inverse.csv")),
        without_last_column(&whole.join("inverse.csv"))
    );
    let k: Value = serde_json::from_str(&read(&parts.join("inverse.json"))).unwrap();
    assert_eq!(k["parameters"], j["parameters"]);
    assert_eq!(k["misfit_rmse"], j["misfit_rmse"]);
    // A different target is refused on resume.
    let other = write(&dir, "other.json", r#"{"e0": 0.35, "h_s_pa": 1e9, "n": 0.5}"#);
    let (code, _, err) = search(&other, &parts, &["--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("target differs"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Recovery: the mean curve of three packings that granudem itself simulated
/// at μk = 0.15, tanθr = 0.063 (off every point of the search's design),
/// with seeds 17–19 (seeds the search does not use) and their standard error
/// as `e_sd`, is the target. The search on the recovery fixture (300 grains,
/// global e, box μk 0.02–0.6, tanθr 0.02–0.12) must reach it within twice
/// the noise (the realisation noise and the target's `e_sd` in quadrature),
/// identify μk (which moves e(100 kPa) by about 0.15 across the box, against
/// about 0.02 between seeds) with its true value inside its `ci95`, and say
/// that tanθr (whose effect is within the noise) is not identifiable, its
/// `ci95` the range that fits.
#[test]
fn a_simulated_curve_is_reached_and_its_intervals_hold_the_truth() {
    let dir = root("recovery");
    let fixture = format!("{}/tests/fixtures/inverse_recovery.json", env!("CARGO_MANIFEST_DIR"));
    let truth = [("mu_k", 0.15), ("tan_theta_r", 0.063)];
    // The target: the fixture at that one point with three seeds, the mean
    // and standard error of e where all three records are at rest.
    let mut exp: Value = serde_json::from_str(&read(Path::new(&fixture))).unwrap();
    let gamma_n = exp["base"]["contact"]["gamma_n"].as_f64().unwrap();
    let mu_s = exp["base"]["contact"]["mu_s"].as_f64().unwrap();
    let values = [gamma_n, truth[0].1, mu_s, truth[1].1];
    let points: Vec<Value> = (17..20)
        .map(|seed| serde_json::json!({"id": format!("truth-s{seed}"), "values": values, "seed": seed}))
        .collect();
    exp["sweep"] = serde_json::json!({"design": "points", "parameters": {}, "points": points});
    exp.as_object_mut().unwrap().remove("inverse");
    let simulated = write(&dir, "truth.json", &exp.to_string());
    let truth_out = dir.join("truth");
    let (code, out, err) = granudem(&["-q", "calibrate", &simulated, "--out", truth_out.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let curves = read(&truth_out.join("curves.csv"));
    let mut lines = curves.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (p, e, rest) = (col("target_pa"), col("e"), col("quasi_static"));
    let mut by_level: Vec<(String, Vec<f64>)> = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        if f[rest] != "true" {
            continue;
        }
        match by_level.iter_mut().find(|(q, _)| q == f[p]) {
            Some((_, v)) => v.push(f[e].parse().unwrap()),
            None => by_level.push((f[p].to_string(), vec![f[e].parse().unwrap()])),
        }
    }
    let mut target = String::from("p_pa,e,e_sd\n");
    for (p, v) in by_level.iter().filter(|(_, v)| v.len() == 3) {
        let mean = v.iter().sum::<f64>() / 3.0;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        target.push_str(&format!("{p},{mean:.6},{:.6}\n", sd / 3f64.sqrt()));
    }
    assert!(
        target.lines().count() > 8,
        "too few levels at rest in all three packings:\n{target}"
    );
    let target = write(&dir, "target.csv", &target);

    let found = dir.join("found");
    let (code, out, err) = granudem(&[
        "-q",
        "calibrate",
        &fixture,
        "--target",
        &target,
        "--out",
        found.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let j: Value = serde_json::from_str(&read(&found.join("inverse.json"))).unwrap();
    println!("{}", j["message"]);
    // The noise the verdict is judged on: the realisation noise and the
    // target's own e_sd in quadrature.
    let misfit = j["misfit_rmse"].as_f64().unwrap();
    let noise = j["noise_rmse"]
        .as_f64()
        .unwrap()
        .hypot(j["target_sd_rms"].as_f64().unwrap());
    assert_eq!(j["reachable"], true, "{}", j["message"]);
    assert!(misfit <= 2.0 * noise, "misfit {misfit} against noise {noise}");
    for (name, value) in truth {
        let q = &j["parameters"][name];
        let ci = q["ci95"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        println!(
            "{name}: true {value}, found {} in [{lo}, {hi}], identifiable {}",
            q["value"], q["identifiable"]
        );
        assert!(
            lo <= value && value <= hi,
            "{name} = {value} is outside its ci95 [{lo}, {hi}]"
        );
    }
    assert_eq!(
        j["parameters"]["mu_k"]["identifiable"], true,
        "mu_k's effect is several times the noise: {}",
        j["message"]
    );
    // tanθr moves e by less than the noise across its box: a range, never a
    // sharp value.
    assert_eq!(
        j["parameters"]["tan_theta_r"]["identifiable"], false,
        "tan_theta_r's effect is within the noise: {}",
        j["message"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
