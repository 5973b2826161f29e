mod common;
use granudem::step::Stepper;
#[test]
#[ignore]
fn debug_rattler() {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string("/tmp/p150.json").unwrap()).unwrap();
    let built = common::build(&v);
    let mut world = built.world;
    let mut st = Stepper::new();
    st.prime(&mut world).unwrap();
    let target = 58;
    while world.time < 0.4 {
        st.step(&mut world).unwrap();
        if world.step % 2000 == 0 && world.time > 0.25 {
            let p = &world.particles;
            let mut s = format!(
                "t {:.4} v {:.3e} w {:.3e} |",
                world.time,
                p.velocity[target].norm(),
                p.angular_velocity[target].norm()
            );
            for (k, side) in world.neighbours.incident(target) {
                let r = &st.forces.pair[k];
                if r.touching() {
                    s += &format!(
                        " [{}{:?} fn {:.2e} ft {:.2e} m {:.2e} h/R {:.1e}]",
                        side,
                        world.pair_state[k],
                        r.elastic + r.damping,
                        r.tangential.norm(),
                        r.moment.norm(),
                        r.overlap / 1e-3
                    );
                }
            }
            for wi in 0..world.walls.len() {
                let r = &st.forces.wall[target * world.walls.len() + wi];
                if r.touching() {
                    s += &format!(
                        " [W{:?} fn {:.2e} ft {:.2e} m {:.2e}]",
                        world.wall_state[target * world.walls.len() + wi],
                        r.elastic + r.damping,
                        r.tangential.norm(),
                        r.moment.norm()
                    );
                }
            }
            println!("{s}");
        }
    }
}
