//! The part of the mesh the particles can reach during one fluid step: blocks of
//! [`BLOCK`]^3 cells within `margin` cells of a particle's cell. The frozen face data the
//! particles interpolate (fluid velocity, Lambda, div(tau)) are needed only there, and a packed
//! aggregate covers a few thousand of the 2 million cells of a 128^3 mesh, so the per-step
//! work of building them shrinks with it.
//!
//! The margin covers the interpolation stencil (one cell either side of the particle's cell)
//! and the particle's motion during the step (at most `particle_cfl` <= 1 cell, section 2.5),
//! with one cell to spare for the acceleration within the step. Faces outside the region
//! hold NaN, so a read outside it could not go unnoticed: it would stop the run with a
//! non-finite force.

/// Cells per block edge.
pub const BLOCK: usize = 8;

/// Cells of margin around each particle's cell (stencil 1 + motion 1 + spare 1).
pub const MARGIN: usize = 3;

/// A set of blocks of the n^3 mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Region {
    n: usize,
    /// Blocks per axis (the last may be partial).
    nb: usize,
    /// Membership per block, index bi + nb (bj + nb bk).
    mask: Vec<bool>,
    /// The member blocks in increasing index order.
    blocks: Vec<usize>,
}

impl Region {
    /// The empty region of an `n`^3 mesh.
    pub fn empty(n: usize) -> Self {
        let nb = n.div_ceil(BLOCK);
        Region {
            n,
            nb,
            mask: vec![false; nb * nb * nb],
            blocks: Vec::new(),
        }
    }

    /// The blocks within `margin` cells of the cell of any position in `pos` (periodic box of
    /// side n dx).
    pub fn around(n: usize, dx: f64, pos: &[[f64; 3]], margin: usize) -> Self {
        let mut r = Region::empty(n);
        let nb = r.nb;
        let m = margin.min(n) as i64;
        let ni = n as i64;
        for x in pos {
            let c: [i64; 3] = std::array::from_fn(|d| ((x[d] / dx).floor() as i64).rem_euclid(ni));
            // The block range of each axis: the blocks of cells c - m ..= c + m (wrapped).
            let range = |d: usize| {
                let mut b: Vec<usize> = Vec::with_capacity(3);
                for cell in c[d] - m..=c[d] + m {
                    let bl = cell.rem_euclid(ni) as usize / BLOCK;
                    if !b.contains(&bl) {
                        b.push(bl);
                    }
                }
                b
            };
            let (bx, by, bz) = (range(0), range(1), range(2));
            for &k in &bz {
                for &j in &by {
                    for &i in &bx {
                        r.mask[i + nb * (j + nb * k)] = true;
                    }
                }
            }
        }
        r.blocks = (0..r.mask.len()).filter(|&b| r.mask[b]).collect();
        r
    }

    /// Whether block `b` is a member.
    pub fn contains_block(&self, b: usize) -> bool {
        self.mask.get(b).copied().unwrap_or(false)
    }

    /// Whether the cell (i, j, k) lies in a member block.
    pub fn contains_cell(&self, i: usize, j: usize, k: usize) -> bool {
        let nb = self.nb;
        self.contains_block(i / BLOCK + nb * (j / BLOCK + nb * (k / BLOCK)))
    }

    /// The member blocks, in increasing index order.
    pub fn blocks(&self) -> &[usize] {
        &self.blocks
    }

    /// Number of cells in the region.
    pub fn cell_count(&self) -> usize {
        self.blocks
            .iter()
            .map(|&b| self.block_cells(b).count())
            .sum()
    }

    /// The cell indices i + n (j + n k) of block `b`, k slowest.
    pub fn block_cells(&self, b: usize) -> impl Iterator<Item = usize> + '_ {
        let (n, nb) = (self.n, self.nb);
        let (bi, bj, bk) = (b % nb, (b / nb) % nb, b / (nb * nb));
        let span = move |bl: usize| bl * BLOCK..((bl + 1) * BLOCK).min(n);
        span(bk).flat_map(move |k| {
            span(bj).flat_map(move |j| span(bi).map(move |i| i + n * (j + n * k)))
        })
    }

    /// All cell indices of the region, block by block.
    pub fn cells(&self) -> impl Iterator<Item = usize> + '_ {
        self.blocks.iter().flat_map(move |&b| self.block_cells(b))
    }

    /// The cell indices of block `b` in z-plane `k` (none when the block does not span it),
    /// j slowest.
    pub fn block_plane_cells(&self, b: usize, k: usize) -> impl Iterator<Item = usize> + '_ {
        let (n, nb) = (self.n, self.nb);
        let (bi, bj, bk) = (b % nb, (b / nb) % nb, b / (nb * nb));
        let span = move |bl: usize| bl * BLOCK..((bl + 1) * BLOCK).min(n);
        let planes = if k / BLOCK == bk { k..k + 1 } else { 0..0 };
        planes.flat_map(move |k| {
            span(bj).flat_map(move |j| span(bi).map(move |i| i + n * (j + n * k)))
        })
    }

    /// The cell indices of the region in z-plane `k`, block by block: finer pieces than a slab
    /// for the threads when the region is a few blocks.
    pub fn plane_cells(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        self.slab_blocks(k / BLOCK)
            .iter()
            .flat_map(move |&b| self.block_plane_cells(b, k))
    }

    /// The member blocks of slab `bk`, the z-planes bk BLOCK .. (bk + 1) BLOCK (contiguous in
    /// the increasing block order, whose slowest index is the slab's).
    pub fn slab_blocks(&self, bk: usize) -> &[usize] {
        let per = self.nb * self.nb;
        let lo = self.blocks.partition_point(|&b| b < bk * per);
        let hi = self.blocks.partition_point(|&b| b < (bk + 1) * per);
        &self.blocks[lo..hi]
    }

    /// The cell indices of the region in slab `bk` ([`Self::slab_blocks`]).
    pub fn slab_cells(&self, bk: usize) -> impl Iterator<Item = usize> + '_ {
        self.slab_blocks(bk)
            .iter()
            .flat_map(move |&b| self.block_cells(b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every cell within the margin of a particle (periodic distance per axis) is in the
    /// region, for particles near a corner of the box and on an n that is not a multiple of
    /// the block; and a far cell is not.
    #[test]
    fn region_covers_the_margin_across_the_periodic_boundary() {
        for n in [20usize, 32] {
            let dx = 0.5;
            let l = n as f64 * dx;
            let pos = [[0.1, l - 0.2, 0.3 * l], [0.5 * l, 0.5 * l, 0.5 * l]];
            let r = Region::around(n, dx, &pos, MARGIN);
            let cell = |x: f64| ((x / dx).floor() as i64).rem_euclid(n as i64);
            let dist = |a: i64, b: i64| {
                let d = (a - b).rem_euclid(n as i64);
                d.min(n as i64 - d)
            };
            let mut inside = 0;
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let near = pos.iter().any(|x| {
                            dist(i as i64, cell(x[0])) <= MARGIN as i64
                                && dist(j as i64, cell(x[1])) <= MARGIN as i64
                                && dist(k as i64, cell(x[2])) <= MARGIN as i64
                        });
                        if near {
                            assert!(r.contains_cell(i, j, k), "n {n}: ({i},{j},{k})");
                            inside += 1;
                        }
                    }
                }
            }
            assert!(inside > 0);
            assert!(
                r.cell_count() < n * n * n,
                "n {n}: the region is not everything"
            );
            let cells: Vec<usize> = r.cells().collect();
            assert_eq!(cells.len(), r.cell_count());
            // slab by slab: the same cells, each inside its slab's z-planes
            let slabs = n.div_ceil(BLOCK);
            let by_slab: Vec<usize> = (0..slabs).flat_map(|s| r.slab_cells(s)).collect();
            assert_eq!(by_slab, cells);
            // plane by plane: the same cells, each in its plane
            let mut by_plane: Vec<usize> = (0..n).flat_map(|k| r.plane_cells(k)).collect();
            assert!((0..n).all(|k| r.plane_cells(k).all(|c| c / (n * n) == k)));
            by_plane.sort_unstable();
            let mut sorted_cells = cells.clone();
            sorted_cells.sort_unstable();
            assert_eq!(by_plane, sorted_cells);
            for s in 0..slabs {
                assert!(
                    r.slab_cells(s)
                        .all(|c| (s * BLOCK..(s + 1) * BLOCK).contains(&(c / (n * n))))
                );
            }
            let mut sorted = cells.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), cells.len(), "no cell twice");
        }
    }
}
