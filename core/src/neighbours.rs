//! Neighbour search: a cell list builds a Verlet list with a skin.
//!
//! The list holds every pair (i < j) whose gap is below the skin. It is
//! rebuilt only when some particle has moved more than half the skin since
//! the last build, so no pair can come into contact unseen. Building costs
//! O(N) (counting sort into cells, 27 neighbouring cells per particle);
//! there is no O(N²) path. A lone particle never builds anything.

use crate::particles::{flat, Vec3};

/// Whether some body of `x` (three numbers a body) is farther than √`limit`
/// from its place in `x0`, into `moved`.
#[inline(always)]
fn moved_lanes(x: &[f64], x0: &[f64], limit: f64, moved: &mut bool) {
    assert_eq!(x.len(), x0.len(), "one reference a position");
    let mut m = false;
    for (a, b) in x.chunks_exact(3).zip(x0.chunks_exact(3)) {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        m |= d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > limit;
    }
    *moved = m;
}

crate::simd::simd_versions! {
    /// [`moved_lanes`] at the CPU's widest SIMD width.
    fn moved_simd, moved_versions(x: &[f64], x0: &[f64], limit: f64, moved: &mut bool) = moved_lanes;
}

/// [`moved_lanes`] against two references at once, `x0` within √`limit`
/// and `x1` within √`limit1`, into `moved` (one read of `x` for both).
#[inline(always)]
fn moved_two_lanes(x: &[f64], x0: &[f64], limit: f64, x1: &[f64], limit1: f64, moved: &mut [bool; 2]) {
    assert!(x.len() == x0.len() && x.len() == x1.len(), "one reference a position");
    let (mut m0, mut m1) = (false, false);
    for ((a, b), c) in x.chunks_exact(3).zip(x0.chunks_exact(3)).zip(x1.chunks_exact(3)) {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        m0 |= d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > limit;
        let e = [a[0] - c[0], a[1] - c[1], a[2] - c[2]];
        m1 |= e[0] * e[0] + e[1] * e[1] + e[2] * e[2] > limit1;
    }
    *moved = [m0, m1];
}

crate::simd::simd_versions! {
    /// [`moved_two_lanes`] at the CPU's widest SIMD width.
    fn moved_two_simd, moved_two_versions(x: &[f64], x0: &[f64], limit: f64, x1: &[f64], limit1: f64, moved: &mut [bool; 2]) = moved_two_lanes;
}

/// [`moved_past`] against two references in one sweep: whether some body
/// of `x` is farther than √`limit` from `x0`, and whether some is farther
/// than √`limit1` from `x1`.
pub(crate) fn moved_past_two(x: &[Vec3], x0: &[Vec3], limit: f64, x1: &[Vec3], limit1: f64) -> [bool; 2] {
    assert!(x.len() == x0.len() && x.len() == x1.len(), "one reference a position");
    let moved = |((x, x0), x1): ((&[Vec3], &[Vec3]), &[Vec3])| {
        let mut m = [false; 2];
        moved_two_simd(flat(x), flat(x0), limit, flat(x1), limit1, &mut m);
        m
    };
    let or = |a: [bool; 2], b: [bool; 2]| [a[0] | b[0], a[1] | b[1]];
    const BLOCK: usize = 256;
    if x.len() >= 4096 && rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        x.par_chunks(BLOCK)
            .zip(x0.par_chunks(BLOCK))
            .zip(x1.par_chunks(BLOCK))
            .map(moved)
            .reduce(|| [false; 2], or)
    } else {
        x.chunks(BLOCK)
            .zip(x0.chunks(BLOCK))
            .zip(x1.chunks(BLOCK))
            .map(moved)
            .fold([false; 2], or)
    }
}

/// Whether some body of `x` is farther than √`limit` from its place in
/// `x0`: blocks without an early exit inside (the loop then compiles to
/// SIMD code, at the CPU's width), on both threads for large N.
pub(crate) fn moved_past(x: &[Vec3], x0: &[Vec3], limit: f64) -> bool {
    assert_eq!(x.len(), x0.len(), "one reference a position");
    let moved = |(x, x0): (&[Vec3], &[Vec3])| {
        let mut m = false;
        moved_simd(flat(x), flat(x0), limit, &mut m);
        m
    };
    const BLOCK: usize = 256;
    if x.len() >= 4096 && rayon::current_num_threads() > 1 {
        use rayon::prelude::*;
        x.par_chunks(BLOCK).zip(x0.par_chunks(BLOCK)).any(moved)
    } else {
        x.chunks(BLOCK).zip(x0.chunks(BLOCK)).any(moved)
    }
}

/// Verlet list with skin, pairs sorted by (i, j), and, on demand, the
/// incidence of each particle (which pairs it belongs to, in pair order)
/// for gathering forces in a fixed order.
#[derive(Debug, Clone, Default)]
pub struct VerletList {
    /// Skin distance added to the contact distance, m.
    pub skin: f64,
    /// Candidate pairs, i < j, sorted lexicographically.
    pub pairs: Vec<[u32; 2]>,
    /// Positions at the last build.
    reference: Vec<Vec3>,
    /// CSR offsets into `incidence`, one row per particle.
    incidence_offsets: Vec<u32>,
    /// 2 × pair index + side (0 when the particle is the pair's i, 1 for j).
    incidence: Vec<u32>,
    /// Builds the incidence was made for (`u64::MAX`: none yet).
    incidence_builds: u64,
    /// Number of builds so far.
    pub builds: u64,
}

impl VerletList {
    pub fn new(skin: f64) -> Self {
        VerletList {
            skin,
            incidence_builds: u64::MAX,
            ..Default::default()
        }
    }

    /// Whether a particle has moved more than half the skin since the last build.
    pub fn needs_rebuild(&self, position: &[Vec3]) -> bool {
        if self.reference.len() != position.len() {
            return true;
        }
        let limit = 0.25 * self.skin * self.skin;
        moved_past(position, &self.reference, limit)
    }

    /// [`Self::needs_rebuild`], and in the same sweep whether a particle is
    /// farther than √`limit` from its place in `other` (one a particle;
    /// true whenever the list needs a rebuild).
    pub(crate) fn needs_rebuild_or_moved(&self, position: &[Vec3], other: &[Vec3], limit: f64) -> [bool; 2] {
        if self.reference.len() != position.len() || other.len() != position.len() {
            return [self.needs_rebuild(position), true];
        }
        let [rebuild, moved] = moved_past_two(position, &self.reference, 0.25 * self.skin * self.skin, other, limit);
        [rebuild, moved || rebuild]
    }

    /// Rebuilds the list. Returns, for each new pair, the index of the same
    /// pair in the old list (so that per-contact history can be carried).
    /// The incidence is not made here: only the stages that read it pay
    /// for it, through [`Self::make_incidence`].
    pub fn rebuild(&mut self, position: &[Vec3], radius: &[f64]) -> Vec<Option<u32>> {
        let old = std::mem::take(&mut self.pairs);
        let n = position.len();
        self.builds += 1;
        self.reference.clear();
        self.reference.extend_from_slice(position);
        if n >= 2 {
            self.pairs = build_pairs(position, radius, self.skin);
        }
        // Map new pairs to old ones (both sorted): two-pointer merge.
        let mut map = vec![None; self.pairs.len()];
        let mut o = 0usize;
        for (k, p) in self.pairs.iter().enumerate() {
            while o < old.len() && old[o] < *p {
                o += 1;
            }
            if o < old.len() && old[o] == *p {
                map[k] = Some(o as u32);
            }
        }
        map
    }

    /// Makes the incidence of the current pairs (CSR, filled in pair order:
    /// deterministic gathering) for `n` particles, unless it is made already.
    pub fn make_incidence(&mut self, n: usize) {
        if self.incidence_builds == self.builds && self.incidence_offsets.len() == n + 1 {
            return;
        }
        let mut counts = vec![0u32; n + 1];
        for p in &self.pairs {
            counts[p[0] as usize + 1] += 1;
            counts[p[1] as usize + 1] += 1;
        }
        for k in 0..n {
            counts[k + 1] += counts[k];
        }
        let mut fill = counts.clone();
        let mut incidence = vec![0u32; 2 * self.pairs.len()];
        for (k, p) in self.pairs.iter().enumerate() {
            for side in 0..2 {
                let a = p[side] as usize;
                incidence[fill[a] as usize] = 2 * k as u32 + side as u32;
                fill[a] += 1;
            }
        }
        self.incidence_offsets = counts;
        self.incidence = incidence;
        self.incidence_builds = self.builds;
    }

    /// Pairs incident on particle `a`, as (pair index, side); none when the
    /// list was never built (fewer than two particles). Needs
    /// [`Self::make_incidence`] after the last build.
    #[inline]
    pub fn incident_or_empty(&self, a: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (s, e) = if a + 1 < self.incidence_offsets.len() {
            self.assert_incidence();
            (
                self.incidence_offsets[a] as usize,
                self.incidence_offsets[a + 1] as usize,
            )
        } else {
            (0, 0)
        };
        self.incidence[s..e]
            .iter()
            .map(|&x| ((x >> 1) as usize, (x & 1) as usize))
    }

    /// Pairs incident on particle `a`, as (pair index, side). Needs
    /// [`Self::make_incidence`] after the last build.
    #[inline]
    pub fn incident(&self, a: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.assert_incidence();
        let (s, e) = (
            self.incidence_offsets[a] as usize,
            self.incidence_offsets[a + 1] as usize,
        );
        self.incidence[s..e]
            .iter()
            .map(|&x| ((x >> 1) as usize, (x & 1) as usize))
    }

    #[inline]
    fn assert_incidence(&self) {
        assert_eq!(
            self.incidence_builds, self.builds,
            "the incidence is read after a neighbour build without make_incidence"
        );
    }
}

/// Particles at or above this many build their pairs on all threads.
const PARALLEL_BUILD_MIN: usize = 4096;

/// The particles sorted into cells (counting sort, stable: each cell's
/// members in order of index), with their coordinates and radii copied in
/// that order, one array each.
struct Cells {
    /// Cells along x, y, z.
    dims: [usize; 3],
    /// Cell of each particle, by index.
    coords: Vec<[u32; 3]>,
    /// Members of cell c: `start[c]..start[c + 1]` of the sorted arrays.
    start: Vec<u32>,
    /// Particle index, x, y, z and radius of each sorted entry.
    id: Vec<u32>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
}

impl Cells {
    /// The grid of cell size ≥ 2 R_max + `skin` over the particles' box.
    fn new(position: &[Vec3], radius: &[f64], skin: f64) -> Self {
        let n = position.len();
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let mut lo = position[0];
        let mut hi = position[0];
        for x in position {
            lo = lo.inf(x);
            hi = hi.sup(x);
        }
        let extent = hi - lo;
        let mut cell = 2.0 * r_max + skin;
        // Bound the grid to O(N) cells even if a particle has flown far away.
        let max_cells = (4 * n).max(64) as f64;
        loop {
            let cells: f64 = (0..3).map(|k| (extent[k] / cell).floor() + 1.0).product();
            if cells <= max_cells {
                break;
            }
            cell *= 1.5;
        }
        let dims = [0, 1, 2].map(|k| ((extent[k] / cell).floor() as usize) + 1);
        let coords: Vec<[u32; 3]> = position
            .iter()
            .map(|x| [0, 1, 2].map(|k| (((x[k] - lo[k]) / cell) as usize).min(dims[k] - 1) as u32))
            .collect();
        let ncell = dims[0] * dims[1] * dims[2];
        let index = |c: &[u32; 3]| (c[2] as usize * dims[1] + c[1] as usize) * dims[0] + c[0] as usize;
        let mut start = vec![0u32; ncell + 1];
        for c in &coords {
            start[index(c) + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut id = vec![0u32; n];
        for (i, c) in coords.iter().enumerate() {
            let c = index(c);
            id[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        let along = |k: usize| id.iter().map(|&i| position[i as usize][k]).collect();
        Cells {
            dims,
            start,
            x: along(0),
            y: along(1),
            z: along(2),
            r: id.iter().map(|&i| radius[i as usize]).collect(),
            coords,
            id,
        }
    }

    /// The sorted entries of the cells x0..=x1 of row (y, z): one run, the
    /// cells along x being next to each other.
    #[inline(always)]
    fn run(&self, x0: usize, x1: usize, y: usize, z: usize) -> (usize, usize) {
        let c = (z * self.dims[1] + y) * self.dims[0];
        (self.start[c + x0] as usize, self.start[c + x1 + 1] as usize)
    }

    /// The rows of particles `from..to`: each i's partners j > i within
    /// reach, sorted, found in the nine runs around its cell by `scan`
    /// (which appends a run's partners to the row after `found` of them and
    /// returns the new count; the row has room for the whole run).
    #[inline(always)]
    fn rows_with<S>(&self, position: &[Vec3], radius: &[f64], from: usize, to: usize, scan: S) -> Vec<[u32; 2]>
    where
        S: Fn(&Cells, (usize, usize), u32, &Vec3, f64, &mut [u32], usize) -> usize,
    {
        let d = self.dims;
        let mut pairs = Vec::with_capacity(5 * (to - from));
        let mut row: Vec<u32> = Vec::new();
        for i in from..to {
            let [cx, cy, cz] = self.coords[i].map(|c| c as usize);
            let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(d[0] - 1));
            let mut found = 0usize;
            for z in cz.saturating_sub(1)..=(cz + 1).min(d[2] - 1) {
                for y in cy.saturating_sub(1)..=(cy + 1).min(d[1] - 1) {
                    let (a, b) = self.run(x0, x1, y, z);
                    // Room for the whole run, and for one 4-entry store
                    // past it (`rows_avx2`).
                    if row.len() < found + (b - a) + 4 {
                        row.resize(found + (b - a) + 4, 0);
                    }
                    found = scan(self, (a, b), i as u32, &position[i], radius[i], &mut row, found);
                }
            }
            let row = &mut row[..found];
            row.sort_unstable();
            pairs.extend(row.iter().map(|&j| [i as u32, j]));
        }
        pairs
    }

    /// [`Self::rows_with`], one candidate at a time. Each is tested without
    /// a branch (about one in six passes, unpredictably): written to the
    /// row, kept by advancing the count. The distance is nalgebra's
    /// `norm_squared` of the difference, (dx² + dy²) + dz², and the reach
    /// (R_i + R_j) + s.
    fn rows(&self, position: &[Vec3], radius: &[f64], skin: f64, from: usize, to: usize) -> Vec<[u32; 2]> {
        let scan =
            |c: &Cells, (a, b): (usize, usize), i: u32, xi: &Vec3, ri: f64, row: &mut [u32], mut found: usize| {
                for k in a..b {
                    let (dx, dy, dz) = (xi.x - c.x[k], xi.y - c.y[k], xi.z - c.z[k]);
                    let reach = ri + c.r[k] + skin;
                    let near = dx * dx + dy * dy + dz * dz < reach * reach;
                    let j = c.id[k];
                    row[found] = j;
                    found += (near & (j > i)) as usize;
                }
                found
            };
        self.rows_with(position, radius, from, to, scan)
    }

    /// [`Self::rows`] four candidates at a time with AVX2, with the same
    /// operations (so the same pairs, bit for bit at the boundary): the
    /// four tests' mask picks one of sixteen byte shuffles ([`COMPRESS4`])
    /// that packs the kept partners to the front of a 4-entry store, and
    /// the count advances by the kept ones; a run's last one to three
    /// candidates take masked loads. Faster than the scalar scan, whose
    /// loop keeps a bounds check and a reload of each array's address at
    /// every candidate.
    ///
    /// # Safety
    /// The CPU has AVX2 and POPCNT, and every particle index is below 2³¹
    /// (the partner test compares them as signed 32-bit integers).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn rows_avx2(&self, position: &[Vec3], radius: &[f64], skin: f64, from: usize, to: usize) -> Vec<[u32; 2]> {
        use std::arch::x86_64::*;
        let scan = |c: &Cells, (a, b): (usize, usize), i: u32, xi: &Vec3, ri: f64, row: &mut [u32], found: usize| {
            // SAFETY: AVX2 (the caller's); the full loads read k..k + 4 ≤ b
            // and the masked ones only lanes below b, within the sorted
            // arrays (`run`); the row has room for b − a entries after
            // `found` and one 4-entry store past them (`rows_with`), and
            // found never passes its start plus the candidates done.
            unsafe {
                let (px, py, pz) = (_mm256_set1_pd(xi.x), _mm256_set1_pd(xi.y), _mm256_set1_pd(xi.z));
                let (ri, skin) = (_mm256_set1_pd(ri), _mm256_set1_pd(skin));
                let above = _mm_set1_epi32(i as i32);
                let out = row.as_mut_ptr();
                let mut found = found;
                let mut k = a;
                let mut test = |x: __m256d, y: __m256d, z: __m256d, r: __m256d, j: __m128i, valid: i32| {
                    let (dx, dy, dz) = (_mm256_sub_pd(px, x), _mm256_sub_pd(py, y), _mm256_sub_pd(pz, z));
                    let d2 = _mm256_add_pd(
                        _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                        _mm256_mul_pd(dz, dz),
                    );
                    let reach = _mm256_add_pd(_mm256_add_pd(ri, r), skin);
                    let near = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d2, _mm256_mul_pd(reach, reach)));
                    let partner = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(j, above)));
                    let keep = (near & partner & valid) as usize;
                    let packed = _mm_shuffle_epi8(j, _mm_load_si128(COMPRESS4.0[keep].as_ptr() as *const __m128i));
                    _mm_storeu_si128(out.add(found) as *mut __m128i, packed);
                    found += keep.count_ones() as usize;
                };
                while k + 4 <= b {
                    let at = |v: &[f64]| _mm256_loadu_pd(v.as_ptr().add(k));
                    let j = _mm_loadu_si128(c.id.as_ptr().add(k) as *const __m128i);
                    test(at(&c.x), at(&c.y), at(&c.z), at(&c.r), j, 0xf);
                    k += 4;
                }
                if k < b {
                    let valid = (1i32 << (b - k)) - 1;
                    let lanes = _mm_cmpgt_epi32(_mm_set1_epi32(b as i32 - k as i32), _mm_setr_epi32(0, 1, 2, 3));
                    let wide = _mm256_cvtepi32_epi64(lanes);
                    let at = |v: &[f64]| _mm256_maskload_pd(v.as_ptr().add(k), wide);
                    let j = _mm_maskload_epi32(c.id.as_ptr().add(k) as *const i32, lanes);
                    test(at(&c.x), at(&c.y), at(&c.z), at(&c.r), j, valid);
                }
                found
            }
        };
        self.rows_with(position, radius, from, to, scan)
    }

    /// [`Self::rows`] eight candidates at a time, with the same operations
    /// (so the same pairs, bit for bit at the boundary); the partners are
    /// compressed into the row.
    ///
    /// # Safety
    /// The CPU has AVX-512 F and VL.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn rows_avx512(
        &self,
        position: &[Vec3],
        radius: &[f64],
        skin: f64,
        from: usize,
        to: usize,
    ) -> Vec<[u32; 2]> {
        use std::arch::x86_64::*;
        let scan = |c: &Cells, (a, b): (usize, usize), i: u32, xi: &Vec3, ri: f64, row: &mut [u32], found: usize| {
            // SAFETY: AVX-512 F and VL (the caller's); the loads are
            // masked to a..b, within the sorted arrays (`run`); the row has
            // room for b − a entries after `found` (`rows_with`), and a
            // compressed store writes only the kept ones.
            unsafe {
                let (px, py, pz) = (_mm512_set1_pd(xi.x), _mm512_set1_pd(xi.y), _mm512_set1_pd(xi.z));
                let (ri, skin) = (_mm512_set1_pd(ri), _mm512_set1_pd(skin));
                let above = _mm256_set1_epi32(i as i32);
                let mut found = found;
                let mut k = a;
                while k < b {
                    let m = (((1u32 << (b - k).min(8)) - 1) & 0xff) as __mmask8;
                    let dx = _mm512_sub_pd(px, _mm512_maskz_loadu_pd(m, c.x.as_ptr().add(k)));
                    let dy = _mm512_sub_pd(py, _mm512_maskz_loadu_pd(m, c.y.as_ptr().add(k)));
                    let dz = _mm512_sub_pd(pz, _mm512_maskz_loadu_pd(m, c.z.as_ptr().add(k)));
                    let d2 = _mm512_add_pd(
                        _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                        _mm512_mul_pd(dz, dz),
                    );
                    let reach = _mm512_add_pd(_mm512_add_pd(ri, _mm512_maskz_loadu_pd(m, c.r.as_ptr().add(k))), skin);
                    let near = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(m, d2, _mm512_mul_pd(reach, reach));
                    let j = _mm256_maskz_loadu_epi32(m, c.id.as_ptr().add(k) as *const i32);
                    let keep = _mm256_mask_cmpgt_epu32_mask(near, j, above);
                    _mm256_mask_compressstoreu_epi32(row.as_mut_ptr().add(found) as *mut i32, keep, j);
                    found += keep.count_ones() as usize;
                    k += 8;
                }
                found
            }
        };
        self.rows_with(position, radius, from, to, scan)
    }
}

/// For each 4-bit mask, the byte shuffle that moves the 32-bit lanes whose
/// bit is set to the front, in order (the rest filled with lane 0).
#[cfg(target_arch = "x86_64")]
#[repr(C, align(16))]
struct Compress4([[u8; 16]; 16]);

#[cfg(target_arch = "x86_64")]
static COMPRESS4: Compress4 = {
    let mut t = [[0u8; 16]; 16];
    let mut m = 0;
    while m < 16 {
        let (mut out, mut lane) = (0, 0);
        while lane < 4 {
            if m & (1 << lane) != 0 {
                let mut b = 0;
                while b < 4 {
                    t[m][4 * out + b] = (4 * lane + b) as u8;
                    b += 1;
                }
                out += 1;
            }
            lane += 1;
        }
        m += 1;
    }
    Compress4(t)
};

/// All pairs with gap below `skin`, by a cell list of cell size ≥ 2 R_max + skin.
///
/// Rows (one particle i, its partners j > i sorted) come in order of i, so
/// the list is the same on any number of threads and at any SIMD width.
/// Each particle's candidates are the nine runs of three cells along x
/// around its own ([`Cells`]).
fn build_pairs(position: &[Vec3], radius: &[f64], skin: f64) -> Vec<[u32; 2]> {
    let n = position.len();
    let cells = Cells::new(position, radius, skin);
    #[cfg(target_arch = "x86_64")]
    let wide = is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl");
    #[cfg(target_arch = "x86_64")]
    let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("popcnt") && n <= i32::MAX as usize;
    let rows = |from: usize, to: usize| {
        #[cfg(target_arch = "x86_64")]
        if wide {
            // SAFETY: the CPU has the features.
            return unsafe { cells.rows_avx512(position, radius, skin, from, to) };
        }
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the CPU has the feature, and the indices fit.
            return unsafe { cells.rows_avx2(position, radius, skin, from, to) };
        }
        cells.rows(position, radius, skin, from, to)
    };
    let threads = rayon::current_num_threads();
    if n >= PARALLEL_BUILD_MIN && threads > 1 {
        use rayon::prelude::*;
        let chunk = n.div_ceil(4 * threads);
        let parts: Vec<Vec<[u32; 2]>> = (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|c| rows(c * chunk, ((c + 1) * chunk).min(n)))
            .collect();
        parts.concat()
    } else {
        rows(0, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Each SIMD width finds a body moved past the limit wherever it is in
    /// the block (the lanes and the remainder), and none when all stay
    /// within it, including one exactly at it.
    #[test]
    fn moved_lanes_find_the_one_body_past_the_limit() {
        let n = 3 * 8 + 5;
        let x0: Vec<Vec3> = (0..n).map(|b| Vec3::new(b as f64, -0.5 * b as f64, 1.0)).collect();
        let limit = 0.25;
        for version in moved_versions::all() {
            let mut x = x0.clone();
            // 0.5 exactly: d² = limit, not past it.
            x[3].y += 0.5;
            let mut m = true;
            version(flat(&x), flat(&x0), limit, &mut m);
            assert!(!m, "no body past the limit");
            for b in 0..n {
                let mut y = x.clone();
                y[b].z += 0.51;
                version(flat(&y), flat(&x0), limit, &mut m);
                assert!(m, "body {b} moved past the limit");
            }
        }
    }

    /// Each SIMD width gives both flags of the two-reference test as the
    /// one-reference test gives each, wherever the one moved body is.
    #[test]
    fn moved_two_lanes_agree_with_one_reference_at_a_time() {
        let n = 3 * 8 + 5;
        let x0: Vec<Vec3> = (0..n).map(|b| Vec3::new(b as f64, -0.5 * b as f64, 1.0)).collect();
        let x1: Vec<Vec3> = x0.iter().map(|x| x + Vec3::new(0.0, 0.0, 0.3)).collect();
        let (limit, limit1) = (0.25, 0.01);
        for version in moved_two_versions::all() {
            for b in 0..n {
                for shift in [0.0, 0.09, 0.2, 0.31, 0.51, 0.81] {
                    let mut y = x0.clone();
                    y[b].z += shift;
                    let mut m = [true; 2];
                    version(flat(&y), flat(&x0), limit, flat(&x1), limit1, &mut m);
                    let one = |r: &[Vec3], l: f64| {
                        let mut o = false;
                        moved_lanes(flat(&y), flat(r), l, &mut o);
                        o
                    };
                    assert_eq!(m, [one(&x0, limit), one(&x1, limit1)], "body {b} moved {shift}");
                    assert_eq!(moved_past_two(&y, &x0, limit, &x1, limit1), m);
                }
            }
        }
    }

    /// Every pair i < j with gap below `skin`, by testing all of them.
    fn brute_force(pos: &[Vec3], rad: &[f64], skin: f64) -> Vec<[u32; 2]> {
        let n = pos.len();
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let reach = rad[i] + rad[j] + skin;
                if (pos[i] - pos[j]).norm_squared() < reach * reach {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        brute
    }

    #[test]
    fn cell_list_finds_exactly_the_brute_force_pairs() {
        let mut rng = SplitMix64::new(3);
        let n = 500;
        let pos: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(rng.range(0.0, 0.1), rng.range(0.0, 0.1), rng.range(0.0, 0.05)))
            .collect();
        let rad: Vec<f64> = (0..n).map(|_| rng.range(0.002, 0.004)).collect();
        let skin = 0.001;
        let mut list = VerletList::new(skin);
        list.rebuild(&pos, &rad);
        list.make_incidence(n);
        let brute = brute_force(&pos, &rad, skin);
        assert_eq!(list.pairs, brute);
        // Incidence covers every pair twice.
        let total: usize = (0..n).map(|a| list.incident(a).count()).sum();
        assert_eq!(total, 2 * brute.len());
    }

    /// Both widths and any number of threads give the brute-force pairs,
    /// including pairs exactly at the reach (a row of spacing 2⁻⁷ m with
    /// radii 2⁻⁹ m and a skin of 2⁻⁸ m, all exact in binary): those are not
    /// in the list.
    #[test]
    fn every_width_and_thread_count_lists_the_same_pairs() {
        let mut rng = SplitMix64::new(11);
        let mut pos: Vec<Vec3> = (0..6000)
            .map(|_| Vec3::new(rng.range(0.0, 0.12), rng.range(0.0, 0.12), rng.range(0.0, 0.06)))
            .collect();
        let mut rad: Vec<f64> = (0..pos.len()).map(|_| rng.range(0.002, 0.003)).collect();
        let (r, skin, spacing) = (2f64.powi(-9), 2f64.powi(-8), 2f64.powi(-7));
        for k in 0..8 {
            pos.push(Vec3::new(0.125 + k as f64 * spacing, 0.0625, 0.03125));
            rad.push(r);
        }
        let n = pos.len();
        let brute = brute_force(&pos, &rad, skin);
        assert!(brute.len() > 2 * n, "a dense enough test: {} pairs", brute.len());
        let lattice = (n - 8) as u32..n as u32;
        assert!(
            !brute.iter().any(|p| lattice.contains(&p[0]) && p[1] == p[0] + 1),
            "exactly at reach is out"
        );
        let cells = Cells::new(&pos, &rad, skin);
        assert_eq!(cells.rows(&pos, &rad, skin, 0, n), brute, "one at a time");
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl") {
            // SAFETY: the CPU has the features.
            let wide = unsafe { cells.rows_avx512(&pos, &rad, skin, 0, n) };
            assert_eq!(wide, brute, "eight at a time");
        }
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("popcnt") {
            // SAFETY: the CPU has the features; n < 2³¹.
            let four = unsafe { cells.rows_avx2(&pos, &rad, skin, 0, n) };
            assert_eq!(four, brute, "four at a time");
        }
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let pairs = pool.install(|| build_pairs(&pos, &rad, skin));
            assert_eq!(pairs, brute, "{threads} threads");
        }
    }
}
