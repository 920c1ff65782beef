//! Neighbour search: a cell list producing candidate pairs (i < j) sorted by
//! (i, j), with a Verlet skin. The list is a cache: it is rebuilt when any
//! particle has moved more than half the skin since the last build, and the
//! forces do not depend on when that happens (non-touching candidates
//! contribute nothing, and every particle sums its pairs in the order of its
//! partners' ids). At each build the particles are also re-sorted in storage
//! by cell, so that the pairs of a chunk of particles mostly stay inside it.

use crate::model::Vec3;
use rayon::prelude::*;

/// Flag of a [`PairIndex`] entry whose particle is the pair's second (j).
pub const SECOND: u32 = 1 << 31;

/// Per-particle index of its pairs, in increasing pair order (CSR):
/// entries of particle i are `entries[offsets[i]..offsets[i + 1]]`, each the
/// pair index, with [`SECOND`] set where i is the pair's j.
#[derive(Debug, Clone, Default)]
pub struct PairIndex {
    pub offsets: Vec<u32>,
    pub entries: Vec<u32>,
    /// The particle of each entry (`owner[q] = i` for every q in
    /// `offsets[i]..offsets[i + 1]`), so that a pass can visit a chunk's
    /// entries in one flat loop and still know whose they are.
    pub owner: Vec<u32>,
    /// Where each pair's two entries are: `[q_i, q_j]`, its entry in its
    /// first particle's list and in its second's.
    pub pair_entries: Vec<[u32; 2]>,
}

#[derive(Debug, Clone)]
pub struct NeighbourList {
    /// Positions at the last build [m].
    pub reference: Vec<Vec3>,
    pub skin: f64,
    /// Centre-to-centre reach beyond r_i + r_j + skin of a pair of wet
    /// particles (the bridge rupture distance), by class pair.
    pub extra_reach: Vec<f64>,
    pub index: PairIndex,
    pub builds: u64,
    cell_size: f64,
    lo: Vec3,
    dims: [usize; 3],
}

impl NeighbourList {
    /// `half_extent` bounds |x|, |y| and |z| of the domain (particles outside
    /// are clamped into the edge cells); `cell_size` is the reach of the
    /// smallest pair, 2 r_min + skin.
    pub fn new(half_extent: Vec3, cell_size: f64, skin: f64, extra_reach: Vec<f64>) -> Self {
        let lo = -half_extent;
        let dims = [0, 1, 2].map(|k| ((2.0 * half_extent[k] / cell_size).floor() as usize).max(1));
        NeighbourList {
            reference: Vec::new(),
            skin,
            extra_reach,
            index: PairIndex::default(),
            builds: 0,
            cell_size,
            lo,
            dims,
        }
    }

    /// Largest squared displacement since the last build exceeds (skin/2)^2?
    /// A rebuild is due once a particle moved more than half the skin since
    /// the last build: this squared distance [m^2].
    pub fn rebuild_displacement_squared(&self) -> f64 {
        0.25 * self.skin * self.skin
    }

    fn cell_of(&self, p: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|k| {
            let c = ((p[k] - self.lo[k]) / self.cell_size).floor();
            (c.max(0.0) as usize).min(self.dims[k] - 1)
        })
    }

    /// Storage order for a build: the particles cut into the blocks of
    /// `block_starts` (the storage index at which each thread's block of
    /// particle chunks starts, and the particle count at the end:
    /// `schedule::block_bounds`) by recursive bisection in space, then in
    /// each block sorted by the Morton (Z-order) index of their cell, by id
    /// inside a cell. Cells close in space are then close in storage in all
    /// three directions, where a row-major order (z, y, x) puts a particle's
    /// neighbours in the next z-plane a whole plane of particles away (about
    /// 30,000 in the 100,000-particle drum, out of the core's cache). The
    /// bisection (each cut across the longest extent of its particles, at
    /// the count its blocks hold) makes the boundary between two threads'
    /// particles a plane: where the Morton order alone was cut at a block's
    /// count, its boundary was a staircase of cells. On the bench drum on 2
    /// threads this leaves 610 candidate pairs across the boundary at a build
    /// instead of 830, and 250 pairs evaluated by the thread that does not
    /// own their first particle instead of 580 (means over 23 builds), each
    /// read by one thread after the other wrote it; the 2-thread step took
    /// 0.966 of its time (`benches/paired.py`, 10 rounds, 2026-12-24). Depends only on positions, ids and the
    /// block counts, never on the current storage order, and changes no bit
    /// of the state: forces are summed by partner id, observables in id
    /// order, and a pair's law is the same bits whichever of its particles
    /// comes first (`ContactModel::new` mirrors the class-pair tables).
    /// Returns `perm`, new index k holding old index `perm[k]`.
    pub fn spatial_order(
        &self,
        positions: &[Vec3],
        id: &[u32],
        block_starts: &[usize],
    ) -> Vec<u32> {
        let mut by_id = vec![0u32; id.len()];
        for (k, &i) in id.iter().enumerate() {
            by_id[i as usize] = k as u32;
        }
        // Each particle's block, by id.
        let mut block = vec![0u32; id.len()];
        if block_starts.len() > 2 && block_starts.last() == Some(&id.len()) {
            let mut items: Vec<(Vec3, u32)> = by_id
                .iter()
                .enumerate()
                .map(|(particle_id, &k)| (positions[k as usize], particle_id as u32))
                .collect();
            bisect(&mut items, block_starts, 0, &mut block);
        }
        let mut keyed: Vec<(u32, u64, u32, u32)> = by_id
            .par_iter()
            .with_min_len(1024)
            .enumerate()
            .map(|(particle_id, &k)| {
                let [cx, cy, cz] = self.cell_of(&positions[k as usize]);
                (
                    block[particle_id],
                    morton(cx, cy, cz),
                    particle_id as u32,
                    k,
                )
            })
            .collect();
        // By block, cell, then id: the keys are unique, so the order is too.
        keyed.par_sort_unstable_by_key(|&(block, cell, particle_id, _)| (block, cell, particle_id));
        keyed.into_par_iter().map(|(_, _, _, k)| k).collect()
    }

    /// Rebuilds the candidate pairs (i < j, sorted) from `positions` and the
    /// per-particle index, each particle's entries in ascending partner id.
    ///
    /// Each pair is found by its larger particle, which searches the cells
    /// within its own reach 2 r_i + skin + extra: with a wide size
    /// distribution the many small particles then look only at their
    /// nearest cells and only the few large ones search far. A pair of equal
    /// radii is found by the particle in the lower cell (flat index, z then
    /// y then x), or in one cell by the lower storage index; so a particle
    /// of the smallest radius, which owns no pair with a larger one, skips
    /// the cells below its own, about half its search. Which particle finds
    /// a pair changes nothing: the pairs are sorted and unique.
    pub fn rebuild(
        &mut self,
        positions: &[Vec3],
        radius: &[f64],
        class: &[u8],
        id: &[u32],
        wet: &[bool],
        n_classes: usize,
    ) -> Vec<[u32; 2]> {
        let n = positions.len();
        let [nx, ny, nz] = self.dims;
        let n_cells = nx * ny * nz;
        // Counting sort of particles into cells (ascending id inside each cell).
        let cells: Vec<usize> = positions
            .par_iter()
            .with_min_len(1024)
            .map(|p| {
                let [cx, cy, cz] = self.cell_of(p);
                (cz * ny + cy) * nx + cx
            })
            .collect();
        let (members, start) = bucket_order(n, n_cells, |i| cells[i]);
        let skin = self.skin;
        let extra = &self.extra_reach;
        let max_extra = if wet.iter().any(|&w| w) {
            extra.iter().copied().fold(0.0, f64::max)
        } else {
            0.0
        };
        let r_min = radius.iter().copied().fold(f64::INFINITY, f64::min);
        let this = &*self;
        // Each task collects its pairs into one vector; the concatenation
        // order does not matter, as the pairs are sorted (and unique) below.
        let pairs: Vec<[u32; 2]> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .fold(Vec::new, |mut out, i| {
                let search = 2.0 * radius[i] + skin + max_extra;
                let span = (search / this.cell_size).ceil() as usize;
                let [cx, cy, cz] = this.cell_of(&positions[i]);
                let own_cell = cells[i];
                // No partner is smaller: only cells from its own on.
                let forward_only = radius[i] == r_min;
                let z0 = if forward_only {
                    cz
                } else {
                    cz.saturating_sub(span)
                };
                for z in z0..=(cz + span).min(nz - 1) {
                    let y0 = if forward_only && z == cz {
                        cy
                    } else {
                        cy.saturating_sub(span)
                    };
                    for y in y0..=(cy + span).min(ny - 1) {
                        let row = (z * ny + y) * nx;
                        let x0 = if forward_only && z == cz && y == cy {
                            cx
                        } else {
                            cx.saturating_sub(span)
                        };
                        let x1 = (cx + span).min(nx - 1);
                        for &j in &members[start[row + x0] as usize..start[row + x1 + 1] as usize] {
                            let j = j as usize;
                            let owns = radius[i] > radius[j]
                                || (radius[i] == radius[j] && (own_cell, i) < (cells[j], j));
                            if !owns {
                                continue;
                            }
                            let bridge_reach = if wet[i] && wet[j] {
                                extra[class[i] as usize * n_classes + class[j] as usize]
                            } else {
                                0.0
                            };
                            let reach = radius[i] + radius[j] + skin + bridge_reach;
                            if (positions[i] - positions[j]).norm_squared() < reach * reach {
                                out.push([i.min(j) as u32, i.max(j) as u32]);
                            }
                        }
                    }
                }
                out
            })
            .reduce(Vec::new, |mut a, mut b| {
                a.append(&mut b);
                a
            });
        let pairs = sorted_pairs(n, &pairs);
        self.index = build_index(n, &pairs, id);
        self.reference = positions.to_vec();
        self.builds += 1;
        pairs
    }
}

/// Gives each of `items` (a position and a particle id) its block: the
/// blocks `first..` of `starts` (cumulative counts, relative to
/// `starts[0]`), cut in halves of blocks across the longest extent of the
/// items, at the count the first half holds (ties by id, NaN last:
/// `f64::total_cmp`), recursively.
fn bisect(items: &mut [(Vec3, u32)], starts: &[usize], first: u32, block: &mut [u32]) {
    if starts.len() <= 2 {
        for &(_, particle_id) in items.iter() {
            block[particle_id as usize] = first;
        }
        return;
    }
    let m = starts.len() / 2;
    let cut = (starts[m] - starts[0]).min(items.len());
    // The items' bounding box, in one pass; the longest axis (the first of
    // equal ones).
    let (lo, hi) = items.iter().fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), (x, _)| (lo.inf(x), hi.sup(x)),
    );
    let extent = hi - lo;
    let axis = (0..3)
        .max_by(|&a, &b| extent[a].total_cmp(&extent[b]).then(b.cmp(&a)))
        .unwrap_or(0);
    if cut > 0 && cut < items.len() {
        items.select_nth_unstable_by(cut, |a, b| {
            a.0[axis].total_cmp(&b.0[axis]).then(a.1.cmp(&b.1))
        });
    }
    let (left, right) = items.split_at_mut(cut);
    bisect(left, &starts[..=m], first, block);
    bisect(right, &starts[m..], first + m as u32, block);
}

/// The Morton index of cell (x, y, z): the bits of the three interleaved
/// (21 bits each, far more cells than a drum has).
fn morton(x: usize, y: usize, z: usize) -> u64 {
    fn spread(v: usize) -> u64 {
        let mut v = (v as u64) & 0x1f_ffff;
        v = (v | v << 32) & 0x1f_0000_0000_ffff;
        v = (v | v << 16) & 0x1f_0000_ff00_00ff;
        v = (v | v << 8) & 0x100f_00f0_0f00_f00f;
        v = (v | v << 4) & 0x10c3_0c30_c30c_30c3;
        v = (v | v << 2) & 0x1249_2492_4924_9249;
        v
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

/// A stable counting sort: the items 0..count ordered by `bucket(k)` (each
/// below `n_buckets`), ascending k inside a bucket. Returns that order and
/// the bucket starts: bucket b holds `order[starts[b]..starts[b + 1]]`.
fn bucket_order(
    count: usize,
    n_buckets: usize,
    bucket: impl Fn(usize) -> usize,
) -> (Vec<u32>, Vec<u32>) {
    let mut starts = vec![0u32; n_buckets + 1];
    for k in 0..count {
        starts[bucket(k) + 1] += 1;
    }
    for b in 0..n_buckets {
        starts[b + 1] += starts[b];
    }
    let mut fill = starts.clone();
    let mut order = vec![0u32; count];
    for k in 0..count {
        let b = bucket(k);
        order[fill[b] as usize] = k as u32;
        fill[b] += 1;
    }
    (order, starts)
}

/// The pairs (i < j, unique) sorted by (i, j): counted into buckets by i
/// (`bucket_order`), then each bucket (a particle's few partners) sorted by
/// j. The order of a full sort, in linear time.
fn sorted_pairs(n: usize, found: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let (order, starts) = bucket_order(found.len(), n, |k| found[k][0] as usize);
    let mut out: Vec<[u32; 2]> = order.iter().map(|&k| found[k as usize]).collect();
    let bounds: Vec<usize> = starts.iter().map(|&s| s as usize).collect();
    for_each_segment(&mut out, &bounds, |_, bucket| {
        bucket.sort_unstable_by_key(|&[_, j]| j)
    });
    out
}

/// CSR index of pairs per particle, each particle's entries in ascending id
/// of the partner, so that sums over a particle's pairs have a fixed order.
pub fn build_index(n: usize, pairs: &[[u32; 2]], id: &[u32]) -> PairIndex {
    let mut offsets = vec![0u32; n + 1];
    for [i, j] in pairs {
        offsets[*i as usize + 1] += 1;
        offsets[*j as usize + 1] += 1;
    }
    for k in 0..n {
        offsets[k + 1] += offsets[k];
    }
    let mut fill = offsets.clone();
    let mut entries = vec![0u32; 2 * pairs.len()];
    for (k, [i, j]) in pairs.iter().enumerate() {
        entries[fill[*i as usize] as usize] = k as u32;
        fill[*i as usize] += 1;
        entries[fill[*j as usize] as usize] = k as u32 | SECOND;
        fill[*j as usize] += 1;
    }
    let partner_id = |e: u32| {
        let [a, b] = pairs[(e & !SECOND) as usize];
        id[if e & SECOND != 0 { a } else { b } as usize]
    };
    // Each entry keyed by its partner's id (high bits); partners are
    // distinct, so each sorted segment is unique.
    let mut keyed: Vec<u64> = entries
        .par_iter()
        .with_min_len(1024)
        .map(|&e| (u64::from(partner_id(e)) << 32) | u64::from(e))
        .collect();
    let bounds: Vec<usize> = offsets.iter().map(|&o| o as usize).collect();
    for_each_segment(&mut keyed, &bounds, |_, segment| segment.sort_unstable());
    entries
        .par_iter_mut()
        .with_min_len(1024)
        .zip(&keyed)
        .for_each(|(e, &k)| *e = k as u32);
    let mut owner = vec![0u32; entries.len()];
    for i in 0..n {
        owner[offsets[i] as usize..offsets[i + 1] as usize].fill(i as u32);
    }
    let mut pair_entries = vec![[0u32; 2]; pairs.len()];
    for (q, &e) in entries.iter().enumerate() {
        pair_entries[(e & !SECOND) as usize][usize::from(e & SECOND != 0)] = q as u32;
    }
    PairIndex {
        offsets,
        entries,
        owner,
        pair_entries,
    }
}

/// Runs `job` on every segment `data[bounds[k]..bounds[k + 1]]` in parallel;
/// segments are disjoint, so the result does not depend on the schedule.
pub fn for_each_segment<T: Send>(
    data: &mut [T],
    bounds: &[usize],
    job: impl Fn(usize, &mut [T]) + Sync,
) {
    let mut segments = Vec::with_capacity(bounds.len().saturating_sub(1));
    let mut rest = data;
    for k in 0..bounds.len().saturating_sub(1) {
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(bounds[k + 1] - bounds[k]);
        segments.push((k, head));
        rest = tail;
    }
    segments
        .into_par_iter()
        .with_min_len(256)
        .for_each(|(k, segment)| job(k, segment));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pseudo-random numbers in [0, 1) from `seed` (a fixed LCG).
    fn uniform_numbers(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A polydisperse bed (three radii, many equal, some particles outside
    /// the domain and so clamped into its edge cells, half of them wet with
    /// an extra reach): the build finds exactly the pairs a test of every
    /// pair finds, sorted, and indexes each twice in ascending partner id.
    #[test]
    fn a_build_lists_every_pair_within_reach_once() {
        let mut uniform = uniform_numbers(12345);
        let n = 1500;
        let radii = [0.5e-3, 1.5e-3, 2.5e-3];
        let half = Vec3::new(0.012, 0.012, 0.01);
        let (mut positions, mut radius, mut class, mut wet) = (vec![], vec![], vec![], vec![]);
        for k in 0..n {
            let c = [0, 0, 0, 0, 0, 0, 0, 1, 1, 2][k % 10];
            // Up to 10 % beyond the domain on every side.
            let x = Vec3::new(
                (2.0 * uniform() - 1.0) * 1.1 * half.x,
                (2.0 * uniform() - 1.0) * 1.1 * half.y,
                (2.0 * uniform() - 1.0) * 1.1 * half.z,
            );
            positions.push(x);
            radius.push(radii[c]);
            class.push(c as u8);
            wet.push(k % 2 == 0);
        }
        // Ids a permutation of storage, as after a re-sort.
        let id: Vec<u32> = (0..n as u32).map(|k| (k * 7 + 3) % n as u32).collect();
        let skin = 0.25e-3;
        // Symmetric in the class pair, as `ContactModel::reach` is.
        let extra: Vec<f64> = (0..9)
            .map(|k| 0.05e-3 * (1 + (k / 3 + k % 3) % 3) as f64)
            .collect();
        let mut list = NeighbourList::new(half, 2.0 * radii[0] + skin, skin, extra.clone());
        let pairs = list.rebuild(&positions, &radius, &class, &id, &wet, 3);
        let mut expected = vec![];
        for i in 0..n {
            for j in i + 1..n {
                let bridge = if wet[i] && wet[j] {
                    extra[class[i] as usize * 3 + class[j] as usize]
                } else {
                    0.0
                };
                let reach = radius[i] + radius[j] + skin + bridge;
                if (positions[i] - positions[j]).norm_squared() < reach * reach {
                    expected.push([i as u32, j as u32]);
                }
            }
        }
        assert!(
            expected.len() > 1000,
            "too few pairs to test: {}",
            expected.len()
        );
        let missing: Vec<_> = expected
            .iter()
            .filter(|p| pairs.binary_search(p).is_err())
            .collect();
        let extra_found: Vec<_> = pairs
            .iter()
            .filter(|p| expected.binary_search(p).is_err())
            .collect();
        assert!(
            missing.is_empty() && extra_found.is_empty() && pairs.len() == expected.len(),
            "{} pairs, {} expected; missing {:?}; not expected {:?}",
            pairs.len(),
            expected.len(),
            &missing[..missing.len().min(5)],
            &extra_found[..extra_found.len().min(5)]
        );
        let index = &list.index;
        assert_eq!(index.entries.len(), 2 * pairs.len());
        for i in 0..n {
            let partners: Vec<u32> = index.entries
                [index.offsets[i] as usize..index.offsets[i + 1] as usize]
                .iter()
                .map(|&e| {
                    let [a, b] = pairs[(e & !SECOND) as usize];
                    let (me, other) = if e & SECOND != 0 { (b, a) } else { (a, b) };
                    assert_eq!(me as usize, i);
                    id[other as usize]
                })
                .collect();
            assert!(
                partners.windows(2).all(|w| w[0] < w[1]),
                "particle {i}: {partners:?}"
            );
        }
        // Each entry's owner, and each pair's two entries.
        for i in 0..n {
            let own = &index.owner[index.offsets[i] as usize..index.offsets[i + 1] as usize];
            assert!(own.iter().all(|&o| o as usize == i), "particle {i}");
        }
        for (k, &[q_i, q_j]) in index.pair_entries.iter().enumerate() {
            assert_eq!(index.entries[q_i as usize], k as u32);
            assert_eq!(index.entries[q_j as usize], k as u32 | SECOND);
        }
    }

    /// The blocks of `spatial_order` hold the counts they are given and are
    /// cut by planes: every particle of a first half lies at or below every
    /// particle of its second half along the cut's axis (the longest
    /// extent: x here), for two and four blocks.
    #[test]
    fn bisection_gives_each_block_its_count_and_cuts_by_planes() {
        let n = 1000usize;
        // A box 4 x 2 x 1 of pseudo-random points.
        let mut next = uniform_numbers(12345);
        let items: Vec<(Vec3, u32)> = (0..n as u32)
            .map(|id| (Vec3::new(4.0 * next(), 2.0 * next(), next()), id))
            .collect();
        for starts in [vec![0, 384, n], vec![0, 192, 384, 768, n]] {
            let mut block = vec![u32::MAX; n];
            bisect(&mut items.clone(), &starts, 0, &mut block);
            for b in 0..starts.len() - 1 {
                let count = block.iter().filter(|&&x| x == b as u32).count();
                assert_eq!(count, starts[b + 1] - starts[b], "block {b} of {starts:?}");
            }
            // The first cut: blocks below starts.len()/2 against the rest, along x.
            let m = (starts.len() / 2) as u32;
            let max_low = (0..n)
                .filter(|&i| block[i] < m)
                .map(|i| items[i].0.x)
                .fold(f64::MIN, f64::max);
            let min_high = (0..n)
                .filter(|&i| block[i] >= m)
                .map(|i| items[i].0.x)
                .fold(f64::MAX, f64::min);
            assert!(max_low <= min_high, "{starts:?}: {max_low} > {min_high}");
        }
    }

    #[test]
    fn morton_interleaves_the_cell_bits() {
        assert_eq!(morton(1, 0, 0), 0b001);
        assert_eq!(morton(0, 1, 0), 0b010);
        assert_eq!(morton(0, 0, 1), 0b100);
        assert_eq!(morton(3, 5, 6), 0b110_101_011);
        let big = (1 << 21) - 1;
        assert_eq!(morton(big, big, big), (1u64 << 63) - 1);
        // Distinct cells, distinct keys: the order is a total order.
        let mut keys: Vec<u64> = (0..8)
            .flat_map(|x| (0..8).flat_map(move |y| (0..8).map(move |z| morton(x, y, z))))
            .collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), 512);
    }
}
