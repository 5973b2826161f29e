//! Probe: time the neighbour list's rebuild (cell list and Verlet list,
//! skin 0.4 mm as in `reference/settle_cylinder`) on a state the settle
//! probe saved.
//!
//! ```text
//! cargo run --release --example settle_probe -- 86 20000 0 1 0 - /tmp/mid.csv
//! RAYON_NUM_THREADS=1 cargo run --release --example rebuild_probe -- /tmp/mid.csv 200
//! ```
use granudem::neighbours::VerletList;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 3 {
        eprintln!("usage: rebuild_probe STATE.csv REPEATS (STATE.csv: x,y,z,R,... a line, as the settle probe saves)");
        std::process::exit(2);
    }
    let text = std::fs::read_to_string(&a[1]).unwrap_or_else(|e| {
        eprintln!("rebuild_probe: cannot read {}: {e}", a[1]);
        std::process::exit(2)
    });
    let reps: usize = a[2].parse().unwrap_or_else(|_| {
        eprintln!("rebuild_probe: REPEATS must be a whole number, got {:?}", a[2]);
        std::process::exit(2)
    });
    let (mut position, mut radius) = (vec![], vec![]);
    for (k, line) in text.lines().enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse())
            .collect::<Result<_, _>>()
            .unwrap_or_else(|_| {
                eprintln!("rebuild_probe: {} line {}: not a list of numbers", a[1], k + 1);
                std::process::exit(2)
            });
        if v.len() < 4 {
            eprintln!("rebuild_probe: {} line {}: needs x, y, z, R", a[1], k + 1);
            std::process::exit(2);
        }
        position.push(nalgebra::Vector3::new(v[0], v[1], v[2]));
        radius.push(v[3]);
    }
    let mut list = VerletList::new(4e-4);
    let mut pairs = 0;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        pairs = list.rebuild(&position, &radius).len();
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "N={} pairs={} threads={} {:.3} ms a build ({} builds)",
        position.len(),
        pairs,
        rayon::current_num_threads(),
        s / reps.max(1) as f64 * 1e3,
        reps
    );
}
