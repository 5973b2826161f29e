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

/// Verlet list with skin, pairs sorted by (i, j), and the incidence of each
/// particle (which pairs it belongs to, in pair order) for gathering forces
/// in a fixed order.
#[derive(Debug, Clone, Default)]
pub struct VerletList {
    /// Skin distance added to the contact distance, m.
    pub skin: f64,
    /// Candidate pairs, i < j, sorted lexicographically.
    pub pairs: Vec<[u32; 2]>,
    /// Positions at the last build.
    reference: Vec<Vec3>,
    /// CSR offsets into `incidence`, one row per particle.
    pub incidence_offsets: Vec<u32>,
    /// 2 × pair index + side (0 when the particle is the pair's i, 1 for j).
    pub incidence: Vec<u32>,
    /// Number of builds so far.
    pub builds: u64,
}

impl VerletList {
    pub fn new(skin: f64) -> Self {
        VerletList {
            skin,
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

    /// Rebuilds the list. Returns, for each new pair, the index of the same
    /// pair in the old list (so that per-contact history can be carried).
    pub fn rebuild(&mut self, position: &[Vec3], radius: &[f64]) -> Vec<Option<u32>> {
        let old = std::mem::take(&mut self.pairs);
        let n = position.len();
        self.builds += 1;
        self.reference = position.to_vec();
        if n >= 2 {
            self.pairs = build_pairs(position, radius, self.skin);
        }
        // Incidence (CSR), filled in pair order: deterministic gathering.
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

    /// Pairs incident on particle `a`, as (pair index, side); none when the
    /// list was never built (fewer than two particles).
    #[inline]
    pub fn incident_or_empty(&self, a: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (s, e) = if a + 1 < self.incidence_offsets.len() {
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

    /// Pairs incident on particle `a`, as (pair index, side).
    #[inline]
    pub fn incident(&self, a: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (s, e) = (
            self.incidence_offsets[a] as usize,
            self.incidence_offsets[a + 1] as usize,
        );
        self.incidence[s..e]
            .iter()
            .map(|&x| ((x >> 1) as usize, (x & 1) as usize))
    }
}

/// All pairs with gap below `skin`, by a cell list of cell size ≥ 2 R_max + skin.
fn build_pairs(position: &[Vec3], radius: &[f64], skin: f64) -> Vec<[u32; 2]> {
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
    let cell_of = |x: &Vec3| -> [usize; 3] { [0, 1, 2].map(|k| (((x[k] - lo[k]) / cell) as usize).min(dims[k] - 1)) };
    let index = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    let ncell = dims[0] * dims[1] * dims[2];
    // Counting sort of particles into cells.
    let mut start = vec![0u32; ncell + 1];
    let cells: Vec<usize> = position.iter().map(|x| index(cell_of(x))).collect();
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (i, &c) in cells.iter().enumerate() {
        members[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    let mut pairs = Vec::with_capacity(4 * n);
    let mut row: Vec<u32> = Vec::with_capacity(64);
    for i in 0..n {
        let ci = cell_of(&position[i]);
        row.clear();
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let c = [ci[0] as i64 + dx, ci[1] as i64 + dy, ci[2] as i64 + dz];
                    if (0..3).any(|k| c[k] < 0 || c[k] >= dims[k] as i64) {
                        continue;
                    }
                    let c = index([c[0] as usize, c[1] as usize, c[2] as usize]);
                    for &j in &members[start[c] as usize..start[c + 1] as usize] {
                        if j as usize <= i {
                            continue;
                        }
                        let reach = radius[i] + radius[j as usize] + skin;
                        if (position[i] - position[j as usize]).norm_squared() < reach * reach {
                            row.push(j);
                        }
                    }
                }
            }
        }
        row.sort_unstable();
        pairs.extend(row.iter().map(|&j| [i as u32, j]));
    }
    pairs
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
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let reach = rad[i] + rad[j] + skin;
                if (pos[i] - pos[j]).norm_squared() < reach * reach {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert_eq!(list.pairs, brute);
        // Incidence covers every pair twice.
        let total: usize = (0..n).map(|a| list.incident(a).count()).sum();
        assert_eq!(total, 2 * brute.len());
    }
}
