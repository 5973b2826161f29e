//! `output.orientation` (§I2, §P3): with it off, the quaternion update is
//! skipped and `particles.csv` leaves out its columns; nothing else changes,
//! since a sphere's forces never read its orientation.

use granudem::bench::throughput;
use granudem::step::Stepper;
use serde_json::json;

#[test]
fn orientation_off_changes_nothing_but_the_orientations() {
    let particles = throughput::positions(1, 3);
    let steps = 3000;
    let run = |orientation: bool| {
        let scene = throughput::scene_with(&particles, steps, false, |s| {
            s["output"]["orientation"] = json!(orientation)
        })
        .unwrap();
        let mut w = scene.build().unwrap().world;
        assert_eq!(w.track_orientation, orientation);
        let mut st = Stepper::new();
        for _ in 0..steps {
            st.step(&mut w).unwrap();
        }
        w
    };
    let (on, off) = (run(true), run(false));
    let p = (&on.particles, &off.particles);
    assert!(p.0.len() > 500, "{} particles", p.0.len());
    let bits =
        |v: &[granudem::particles::Vec3]| v.iter().flat_map(|x| x.iter().map(|c| c.to_bits())).collect::<Vec<_>>();
    assert_eq!(bits(&p.0.position), bits(&p.1.position), "positions");
    assert_eq!(bits(&p.0.velocity), bits(&p.1.velocity), "velocities");
    assert_eq!(bits(&p.0.angular_velocity), bits(&p.1.angular_velocity), "spins");
    // The grains hit the floor and each other, so they turned; untracked,
    // their orientations stayed at rest.
    let turned = p.0.orientation.iter().filter(|q| (q.w - 1.0).abs() > 1e-6).count();
    assert!(turned > p.0.len() / 2, "only {turned} of {} turned", p.0.len());
    assert!(p.1.orientation.iter().all(|q| *q == nalgebra::Quaternion::identity()));
    // particles.csv: the same columns but qw..qz, the same numbers.
    let (a, b) = (granudem::run::particles_csv(&on), granudem::run::particles_csv(&off));
    let drop_q = |line: &str| {
        let f: Vec<&str> = line.split(',').collect();
        [&f[..10], &f[14..]].concat().join(",")
    };
    let mut lines = a.lines().zip(b.lines());
    let (ha, hb) = lines.next().unwrap();
    assert!(ha.contains("qw,qx,qy,qz") && !hb.contains("qw"), "{ha} / {hb}");
    assert_eq!(drop_q(ha), hb);
    for (x, y) in lines {
        assert_eq!(drop_q(x), y);
    }
}
