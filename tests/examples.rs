//! §G3: every scene under `experiments/` parses, builds and runs (short);
//! `granudem schema` prints a JSON Schema of the scene format.

mod common;

use granudem::step::Stepper;

#[test]
fn every_example_scene_parses_and_runs() {
    let dir = format!("{}/experiments", env!("CARGO_MANIFEST_DIR"));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .filter_map(|p| {
            let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            // Experiment files (sweeps) are not scenes; they carry `experiment`.
            v.get("experiment")
                .is_none()
                .then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    names.sort();
    for required in ["billiard", "hertz_impact", "incline", "pour_cylinder"] {
        assert!(
            names.iter().any(|n| n == required),
            "missing example {required}: {names:?}"
        );
    }
    for name in &names {
        let scene = common::example(name);
        let built = common::build(&scene);
        let mut world = built.world;
        let mut stepper = Stepper::new();
        stepper.prime(&mut world).unwrap();
        for _ in 0..200 {
            stepper.step(&mut world).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let obs = granudem::observe::observe(&world, &stepper, 1000);
        assert!(
            obs.kinetic.is_finite() && obs.closure.is_finite(),
            "{name}: non-finite observables"
        );
        println!(
            "{name}: {} particles, dt {:.3e} s, closure {:.2e}",
            world.particles.len(),
            world.dt,
            obs.closure_rel
        );
    }
}

#[test]
fn schema_is_json_and_documents_the_fields() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granudem"))
        .arg("schema")
        .output()
        .unwrap();
    assert!(out.status.success());
    let schema: serde_json::Value = serde_json::from_slice(&out.stdout).expect("schema is JSON");
    let text = schema.to_string();
    for needle in [
        "oquendo_munoz_2008",
        "gamma_n",
        "tan_theta_r",
        "Young's modulus E, Pa",
        "dt_fraction",
    ] {
        assert!(text.contains(needle), "schema lacks `{needle}`");
    }
}

#[test]
fn every_experiment_file_parses_and_lists_its_points() {
    let root = format!("{}/experiments", env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in [root.clone(), format!("{root}/numerics")] {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "json") {
                let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
                if v.get("experiment").is_some() {
                    files.push(p);
                }
            }
        }
    }
    assert!(files.len() >= 4, "experiment files: {files:?}");
    for p in &files {
        let exp =
            granudem::calibrate::experiment::Experiment::load(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let points = exp.points().unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(!points.is_empty(), "{}: no points", p.display());
        // The base scene of every point builds as a scene.
        let scene = exp.scene_for(&points[0]);
        granudem::scene::Scene::from_json(&scene.to_string(), "base")
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
}
