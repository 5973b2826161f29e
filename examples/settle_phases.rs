// granudem on the settle scene, falling + settled phases, as `bench` measures them.
// args: layers falling settled threads
use granudem::bench::throughput;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let layers: usize = a.get(1).map_or(21, |s| s.parse().unwrap());
    let f: u64 = a.get(2).map_or(40000, |s| s.parse().unwrap());
    let s: u64 = a.get(3).map_or(20000, |s| s.parse().unwrap());
    let t: usize = a.get(4).map_or(1, |s| s.parse().unwrap());
    let p = throughput::positions(1, layers);
    let (rows, w) = throughput::run_ours(
        "settle_cylinder",
        &p,
        &[("falling", f), ("settled", s)],
        t,
        false,
        |_| {},
    )
    .unwrap();
    print!("{}", throughput::table(&rows));
    println!("fingerprint {:016x}", throughput::fingerprint(&w));
}
