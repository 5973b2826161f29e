// The machine's limits that bound the AVX-512 pair pass (docs/performance.md,
// "What limits it"), measured on this core, one thread:
// - the clock, from a chain of dependent 512-bit additions (4 cycles each on
//   the Intel cores that have AVX-512; the VM's reported clock is not the
//   one it runs at);
// - the throughput of 512-bit divisions and square roots (eight independent
//   chains), in cycles of that clock;
// - eight scattered 3-vectors into x, y, z registers: three gathers against
//   eight loads and a transpose, indices spread over 40 particles around a
//   moving centre as a packed bed's neighbours are, 5000 particles.
// Without AVX-512, the same at AVX2 width in nanoseconds (`avx2::run`).
// No arguments. Prints one line per figure.
fn main() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512 F.
            unsafe { x86::run() };
            return;
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            unsafe { avx2::run() };
            return;
        }
    }
    println!("this CPU has neither AVX-512 F nor AVX2: nothing to measure");
}

/// Without AVX-512 (the portable pass's CPUs): the same questions at AVX2
/// width, in nanoseconds, and the core's clock from a chain of dependent
/// integer additions (one a cycle): four independent chains
/// of 256-bit divisions and square roots, and four scattered 3-vectors
/// into x, y, z registers by three gathers against four loads and a
/// transpose, with the AVX-512 measurement's indices.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::best;
    use std::arch::x86_64::*;
    use std::hint::black_box;

    /// The four lanes' sum.
    #[target_feature(enable = "avx2")]
    unsafe fn sum(x: __m256d) -> f64 {
        let mut a = [0.0; 4];
        _mm256_storeu_pd(a.as_mut_ptr(), x);
        a.iter().sum()
    }

    /// `n` rounds of a division or, with `root`, of x ← √x + 0.75, on
    /// eight independent chains.
    #[target_feature(enable = "avx2")]
    unsafe fn chains(n: usize, root: bool) -> f64 {
        let mut a = [_mm256_set1_pd(3.0); 8];
        let (b, c) = (_mm256_set1_pd(black_box(1.000_000_1)), _mm256_set1_pd(black_box(0.75)));
        for _ in 0..black_box(n) {
            for x in a.iter_mut() {
                *x = if root {
                    _mm256_add_pd(_mm256_sqrt_pd(*x), c)
                } else {
                    _mm256_div_pd(*x, b)
                };
            }
        }
        a.iter().map(|x| sum(*x)).sum()
    }

    #[target_feature(enable = "avx2")]
    unsafe fn gathers(pos: &[f64], idx: &[u32], reps: usize) -> f64 {
        let mut acc = _mm256_setzero_pd();
        let three = _mm_set1_epi32(3);
        for _ in 0..reps {
            for c in idx.chunks_exact(4) {
                let i3 = _mm_mullo_epi32(_mm_loadu_si128(c.as_ptr() as *const __m128i), three);
                let x = _mm256_i32gather_pd::<8>(pos.as_ptr(), i3);
                let y = _mm256_i32gather_pd::<8>(pos.as_ptr().add(1), i3);
                let z = _mm256_i32gather_pd::<8>(pos.as_ptr().add(2), i3);
                acc = _mm256_add_pd(acc, _mm256_add_pd(x, _mm256_add_pd(y, z)));
            }
        }
        sum(acc)
    }

    #[target_feature(enable = "avx2")]
    unsafe fn loads_and_transpose(pos: &[f64], idx: &[u32], reps: usize) -> f64 {
        let mut acc = _mm256_setzero_pd();
        let p = pos.as_ptr();
        for _ in 0..reps {
            for c in idx.chunks_exact(4) {
                // (x, y, z, next x) of each of the four.
                let (r0, r1, r2, r3) = (
                    _mm256_loadu_pd(p.add(3 * c[0] as usize)),
                    _mm256_loadu_pd(p.add(3 * c[1] as usize)),
                    _mm256_loadu_pd(p.add(3 * c[2] as usize)),
                    _mm256_loadu_pd(p.add(3 * c[3] as usize)),
                );
                // (x0 x1 | z0 z1), (y0 y1 | · ·), (x2 x3 | z2 z3), (y2 y3 | · ·)
                let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
                let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
                let x = _mm256_permute2f128_pd::<0x20>(t0, t2);
                let z = _mm256_permute2f128_pd::<0x31>(t0, t2);
                let y = _mm256_permute2f128_pd::<0x20>(t1, t3);
                acc = _mm256_add_pd(acc, _mm256_add_pd(x, _mm256_add_pd(y, z)));
            }
        }
        sum(acc)
    }

    /// `n` rounds of four dependent 64-bit integer additions: one a cycle
    /// on every x86-64 core, so the rate is the core's clock.
    fn additions(n: usize) -> f64 {
        let mut x = black_box(1u64);
        for _ in 0..black_box(n) {
            // SAFETY: register arithmetic only.
            unsafe {
                std::arch::asm!("add {0}, 1", "add {0}, 1", "add {0}, 1", "add {0}, 1", inout(reg) x);
            }
        }
        x as f64
    }

    /// # Safety
    /// The CPU has AVX2.
    pub unsafe fn run() {
        println!("no AVX-512 F: AVX2 figures, in ns, and the clock");
        let n = 500_000_000;
        let clock = 4.0 * n as f64 / best(|| additions(n)) / 1e9;
        println!("core clock: {clock:.2} GHz (a chain of dependent 64-bit integer additions)");
        let m = 2_000_000;
        let each = |s: f64| s * 1e9 / (8 * m) as f64;
        let division = best(|| chains(m, false));
        println!("256-bit division: {:.2} ns each (throughput)", each(division));
        let root = best(|| chains(m, true));
        println!(
            "256-bit square root: {:.2} ns each (throughput, with its chain's addition)",
            each(root)
        );
        let (pos, idx) = super::bed();
        let reps = 500;
        let batches = (idx.len() / 4 * reps) as f64;
        let g = best(|| gathers(&pos, &idx, reps)) / batches * 1e9;
        let t = best(|| loads_and_transpose(&pos, &idx, reps)) / batches * 1e9;
        println!("four 3-vectors: three gathers {g:.2} ns, four loads and a transpose {t:.2} ns");
    }
}

/// Seconds of the fastest of five calls of `f`.
#[cfg(target_arch = "x86_64")]
fn best(mut f: impl FnMut() -> f64) -> f64 {
    (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// 5000 particles' positions (three numbers each, and room for a 256-bit
/// load past the last) and 12000 indices into them spread over 40
/// particles around a moving centre, as a packed bed's neighbours are.
#[cfg(target_arch = "x86_64")]
fn bed() -> (Vec<f64>, Vec<u32>) {
    let np = 5000;
    let pos: Vec<f64> = (0..3 * np + 8).map(|i| i as f64 * 1e-3).collect();
    let mut s = 12345u64;
    let idx: Vec<u32> = (0..12000)
        .map(|k| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((k / 3) as u32 + ((s >> 33) % 40) as u32).min(np as u32 - 1)
        })
        .collect();
    (pos, idx)
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::best;
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx512f")]
    unsafe fn add_chain(n: usize) -> f64 {
        let mut a = _mm512_set1_pd(1.0);
        let b = _mm512_set1_pd(1e-9);
        for _ in 0..n {
            for _ in 0..4 {
                a = _mm512_add_pd(a, b);
            }
        }
        _mm512_reduce_add_pd(a)
    }

    /// `n` rounds of `op` on eight independent chains from `x0`: the
    /// throughput of `op` when its latency is under eight of it.
    #[target_feature(enable = "avx512f")]
    unsafe fn chains(n: usize, x0: f64, op: impl Fn(__m512d) -> __m512d) -> f64 {
        let mut a = [_mm512_set1_pd(x0); 8];
        for _ in 0..n {
            for x in a.iter_mut() {
                *x = op(*x);
            }
        }
        a.iter().map(|x| _mm512_reduce_add_pd(*x)).sum()
    }

    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn gathers(pos: &[f64], idx: &[u32], reps: usize) -> f64 {
        let mut acc = _mm512_setzero_pd();
        let three = _mm256_set1_epi32(3);
        for _ in 0..reps {
            for c in idx.chunks_exact(8) {
                let i3 = _mm256_mullo_epi32(_mm256_loadu_si256(c.as_ptr() as *const __m256i), three);
                let x = _mm512_i32gather_pd::<8>(i3, pos.as_ptr());
                let y = _mm512_i32gather_pd::<8>(i3, pos.as_ptr().add(1));
                let z = _mm512_i32gather_pd::<8>(i3, pos.as_ptr().add(2));
                acc = _mm512_add_pd(acc, _mm512_add_pd(x, _mm512_add_pd(y, z)));
            }
        }
        _mm512_reduce_add_pd(acc)
    }

    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn loads_and_transpose(pos: &[f64], idx: &[u32], reps: usize) -> f64 {
        let mut acc = _mm512_setzero_pd();
        let p = pos.as_ptr();
        let lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
        let hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
        for _ in 0..reps {
            for c in idx.chunks_exact(8) {
                let row = |l: usize| _mm256_loadu_pd(p.add(3 * c[l] as usize));
                let join = |a: usize, b: usize| _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(row(a)), row(b));
                let (a0, a1, a2, a3) = (join(0, 4), join(1, 5), join(2, 6), join(3, 7));
                let (t0, t1) = (_mm512_unpacklo_pd(a0, a1), _mm512_unpackhi_pd(a0, a1));
                let (t2, t3) = (_mm512_unpacklo_pd(a2, a3), _mm512_unpackhi_pd(a2, a3));
                let x = _mm512_permutex2var_pd(t0, lo, t2);
                let z = _mm512_permutex2var_pd(t0, hi, t2);
                let y = _mm512_permutex2var_pd(t1, lo, t3);
                acc = _mm512_add_pd(acc, _mm512_add_pd(x, _mm512_add_pd(y, z)));
            }
        }
        _mm512_reduce_add_pd(acc)
    }

    /// # Safety
    /// The CPU has AVX-512 F and VL.
    pub unsafe fn run() {
        let n = 20_000_000;
        let ghz = (4 * 4 * n) as f64 / best(|| add_chain(n)) / 1e9;
        println!("clock: {ghz:.2} GHz (dependent 512-bit additions, 4 cycles each)");
        let m = 2_000_000;
        let cycles = |s: f64| s * ghz * 1e9 / (8 * m) as f64;
        let b = _mm512_set1_pd(1.000_000_1);
        let division = best(|| chains(m, 1.0, |x| _mm512_div_pd(x, b)));
        println!("512-bit division: {:.1} cycles each (throughput)", cycles(division));
        // Each chain x ← √x + c stays away from 1 (no shortcut).
        let c = _mm512_set1_pd(0.75);
        let root = best(|| chains(m, 3.0, |x| _mm512_add_pd(_mm512_sqrt_pd(x), c)));
        println!(
            "512-bit square root: {:.1} cycles each (throughput; its chain's addition, 1 of 4 cycles, overlaps)",
            cycles(root)
        );
        let (pos, idx) = super::bed();
        let reps = 500;
        let batches = (idx.len() / 8 * reps) as f64;
        let g = best(|| gathers(&pos, &idx, reps)) / batches * ghz * 1e9;
        let t = best(|| loads_and_transpose(&pos, &idx, reps)) / batches * ghz * 1e9;
        println!("eight 3-vectors: three gathers {g:.1} cycles, eight loads and a transpose {t:.1} cycles");
    }
}
