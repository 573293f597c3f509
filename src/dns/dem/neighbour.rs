//! Neighbour search: a sorted cell list (linear in N_p, periodic images included) that builds a
//! half pair list (each pair once) with a skin, and the brute-force O(N_p^2) reference.
//!
//! Cells are at least as wide as the longest listed centre distance, so each pair is found in
//! its own or one of the 13 "forward" neighbour cells. Only occupied cells are stored (sorted
//! keys; a neighbour cell is found by a cursor per forward offset that moves forward through
//! them, by binary search where it wraps round the box), so a sparse periodic domain of side
//! 400 d_p costs nothing for its empty cells. The skin changes which pairs are listed and when
//! the list is rebuilt, never a force: a listed pair beyond the interaction range adds exact
//! zeros. In a periodic cube the domain needs at least three cells per
//! side (then every neighbour cell and every minimum image is unique); a smaller one is listed
//! by brute force.

use super::particles::ParticleSet;

/// The geometry of the particle domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Domain {
    /// Unbounded space.
    Open,
    /// A triply periodic cube of side `L` (m); distances are minimum-image.
    Periodic(f64),
}

impl Domain {
    /// From the solver's `Option<f64>` convention (None = open space).
    pub fn from_side(side: Option<f64>) -> Self {
        match side {
            Some(l) => Domain::Periodic(l),
            None => Domain::Open,
        }
    }

    /// The separation vector x_j - x_i (minimum image in a periodic cube).
    #[inline(always)]
    pub fn separation(&self, xi: [f64; 3], xj: [f64; 3]) -> [f64; 3] {
        let mut d = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
        if let Domain::Periodic(l) = *self {
            for c in &mut d {
                // c - l round(c/l), without the libm call `round` is on baseline x86-64 (3 %
                // of a 128^3 coupled run): round(q) = 0 for |q| < 0.5 and sign(q) for
                // 0.5 <= |q| < 1.5 (ties away from zero, as `round`), the same bits.
                let q = *c / l;
                let a = q.abs();
                if a < 0.5 {
                    // c - l (+-0) = c + 0: the same bits, -0 included.
                    *c += 0.0;
                } else if a < 1.5 {
                    *c -= l * q.signum();
                } else {
                    *c -= l * q.round();
                }
            }
        }
        d
    }
}

/// Which centre distance makes a pair "interacting": r_ij < r_i + r_j + gap(d_i, d_j).
pub trait PairRange {
    /// The largest surface gap (m) at which spheres of diameters `di`, `dj` interact.
    fn gap(&self, di: f64, dj: f64) -> f64;
}

/// Interaction up to a gap that is a fixed fraction of the equal-size diameter
/// 4 r_i r_j / (r_i + r_j) (the van der Waals cut-off s_max = d_p/4), or contact only (0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GapFraction(pub f64);

impl PairRange for GapFraction {
    #[inline(always)]
    fn gap(&self, di: f64, dj: f64) -> f64 {
        self.0 * 2.0 * di * dj / (di + dj)
    }
}

/// A half pair list (i < j, each pair once, sorted) with a skin, and the per-particle index of
/// its pairs.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    /// The listed pairs; includes pairs up to the interaction range plus the skin.
    pub pairs: Vec<[u32; 2]>,
    /// For particle p, `entries[start[p]..start[p+1]]` are `2 * pair + side` (side 0: p is the
    /// pair's first particle), in pair order: the fixed order of the force gather.
    pub start: Vec<u32>,
    /// See `start`.
    pub entries: Vec<u32>,
    /// Positions when the list was built.
    ref_pos: Vec<[f64; 3]>,
    /// Skin distance, m.
    skin: f64,
    /// Number of builds so far.
    pub builds: u64,
    // Scratch of the cell list.
    keyed: Vec<(u64, u32)>,
    cell_keys: Vec<u64>,
    cell_start: Vec<u32>,
}

impl PairList {
    /// True when some particle has moved more than half the skin since the last build.
    pub fn needs_rebuild(&self, pos: &[[f64; 3]], domain: Domain) -> bool {
        if self.ref_pos.len() != pos.len() {
            return true;
        }
        let _ = domain;
        self.moved_too_far(pos, 0)
    }

    /// True when one of the particles `first..first + pos.len()` (at `pos`) has moved more than
    /// half the skin since the last build; the list must be built for at least that many.
    pub fn moved_too_far(&self, pos: &[[f64; 3]], first: usize) -> bool {
        let lim2 = 0.25 * self.skin * self.skin;
        pos.iter().zip(&self.ref_pos[first..]).any(|(x, x0)| {
            // Displacement, not minimum image: positions are never wrapped by the solver.
            let d = [x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]];
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > lim2
        })
    }

    /// Forces a rebuild at the next [`Self::needs_rebuild`] check.
    pub fn invalidate(&mut self) {
        self.ref_pos.clear();
    }

    /// Rebuilds the list: pairs with r_ij < r_i + r_j + gap + `skin`.
    pub fn build(
        &mut self,
        particles: &ParticleSet,
        domain: Domain,
        range: &impl PairRange,
        skin: f64,
    ) {
        let pos = &particles.pos;
        let dia = &particles.diameter;
        let n = pos.len();
        self.skin = skin;
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        self.pairs.clear();
        self.builds += 1;
        if n == 0 {
            self.build_index(0);
            return;
        }
        let d_max = dia.iter().cloned().fold(0.0, f64::max);
        let reach = d_max + range.gap(d_max, d_max) + skin;
        let listed = |i: usize, j: usize, dx: [f64; 3]| {
            let c = 0.5 * (dia[i] + dia[j]) + range.gap(dia[i], dia[j]) + skin;
            dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2] < c * c
        };
        // Cell grid.
        let (h, nc, origin) = match domain {
            Domain::Periodic(l) => {
                let m = (l / reach).floor();
                if m < 3.0 || 2.0 * reach >= l {
                    // Too few cells for unique images: list all pairs.
                    for i in 0..n {
                        for j in i + 1..n {
                            if listed(i, j, domain.separation(pos[i], pos[j])) {
                                self.pairs.push([i as u32, j as u32]);
                            }
                        }
                    }
                    self.build_index(n);
                    return;
                }
                let m = m.min(1_000_000.0) as u64;
                (l / m as f64, [m; 3], [0.0; 3])
            }
            Domain::Open => open_grid(pos, reach),
        };
        let periodic = matches!(domain, Domain::Periodic(_));
        let coord = |x: [f64; 3]| -> [u64; 3] {
            let mut c = [0u64; 3];
            for k in 0..3 {
                let mut u = x[k] - origin[k];
                // (inside the box rem_euclid is the identity: skip its libm fmod there)
                if let Domain::Periodic(l) = domain
                    && !(0.0..l).contains(&u)
                {
                    u = u.rem_euclid(l);
                }
                c[k] = ((u / h).floor().max(0.0) as u64).min(nc[k] - 1);
            }
            c
        };
        self.keyed.clear();
        self.keyed.extend(
            pos.iter()
                .enumerate()
                .map(|(i, x)| (cell_key(coord(*x), nc), i as u32)),
        );
        self.keyed.sort_unstable();
        self.cell_keys.clear();
        self.cell_start.clear();
        for (idx, &(key, _)) in self.keyed.iter().enumerate() {
            if self.cell_keys.last() != Some(&key) {
                self.cell_keys.push(key);
                self.cell_start.push(idx as u32);
            }
        }
        self.cell_start.push(n as u32);
        let ncells = self.cell_keys.len();
        // Per forward offset, a cursor into the sorted cell keys: the key of a neighbour that
        // does not wrap is the cell's key plus a constant of the offset, so over the cells in
        // key order it only grows, and the cursor finds it by moving forward (amortised O(1)
        // where a binary search per look-up cost most of a build with dispersed particles).
        // Wrapped neighbours are looked up by binary search; the same cells are found either way.
        let mut cursor = [0usize; HALF_STENCIL.len()];
        for c in 0..ncells {
            let key = self.cell_keys[c];
            let cz = key % nc[2];
            let cy = (key / nc[2]) % nc[1];
            let cx = key / (nc[2] * nc[1]);
            let here = &self.keyed[self.cell_start[c] as usize..self.cell_start[c + 1] as usize];
            // Pairs inside the cell.
            for a in 0..here.len() {
                let i = here[a].1 as usize;
                for &(_, jj) in &here[a + 1..] {
                    let j = jj as usize;
                    if listed(i, j, domain.separation(pos[i], pos[j])) {
                        self.pairs.push([i as u32, j as u32]);
                    }
                }
            }
            for (off, cur) in HALF_STENCIL.iter().zip(cursor.iter_mut()) {
                let Some(cn) =
                    forward_neighbour(&self.cell_keys, [cx, cy, cz], *off, nc, periodic, cur)
                else {
                    continue;
                };
                let there =
                    &self.keyed[self.cell_start[cn] as usize..self.cell_start[cn + 1] as usize];
                for &(_, ii) in here {
                    let i = ii as usize;
                    for &(_, jj) in there {
                        let j = jj as usize;
                        if listed(i, j, domain.separation(pos[i], pos[j])) {
                            self.pairs.push([i as u32, j as u32]);
                        }
                    }
                }
            }
        }
        // Each pair as (lower, higher) index, the list sorted: a particle's forward pairs are
        // consecutive and, in a spatially sorted set, their partners are near it in memory.
        for p in &mut self.pairs {
            if p[0] > p[1] {
                p.swap(0, 1);
            }
        }
        self.pairs.sort_unstable();
        self.build_index(n);
    }

    /// The CSR index from particles to their pairs, in pair order.
    fn build_index(&mut self, n: usize) {
        self.start.clear();
        self.start.resize(n + 1, 0);
        for p in &self.pairs {
            self.start[p[0] as usize + 1] += 1;
            self.start[p[1] as usize + 1] += 1;
        }
        for i in 0..n {
            self.start[i + 1] += self.start[i];
        }
        self.entries.clear();
        self.entries.resize(2 * self.pairs.len(), 0);
        let mut fill: Vec<u32> = self.start[..n].to_vec();
        for (k, p) in self.pairs.iter().enumerate() {
            for (side, &q) in p.iter().enumerate() {
                let q = q as usize;
                self.entries[fill[q] as usize] = 2 * k as u32 + side as u32;
                fill[q] += 1;
            }
        }
    }

    /// The listed pairs that interact now (r_ij < r_i + r_j + gap), as sorted (min, max) index
    /// pairs: the set to compare with [`brute_force_pairs`].
    pub fn interacting_pairs(
        &self,
        particles: &ParticleSet,
        domain: Domain,
        range: &impl PairRange,
    ) -> Vec<[u32; 2]> {
        let mut out: Vec<[u32; 2]> = self
            .pairs
            .iter()
            .filter(|p| interacts(particles, domain, range, p[0] as usize, p[1] as usize))
            .map(|p| [p[0].min(p[1]), p[0].max(p[1])])
            .collect();
        out.sort_unstable();
        out
    }
}

/// The key of cell `c` of a grid of `nc` cells (z fastest): the cell order of the sorted list.
#[inline]
fn cell_key(c: [u64; 3], nc: [u64; 3]) -> u64 {
    (c[0] * nc[1] + c[1]) * nc[2] + c[2]
}

/// The index in the sorted `keys` of the cell at offset `off` from cell `c` of a grid of `nc`
/// cells (wrapped in a periodic box, none past an open box's faces), if it is occupied. A
/// neighbour that does not wrap is found by moving `cur`, this offset's cursor, forward: its key
/// only grows over the cells in key order (see [`PairList::build`]); one that wraps by binary
/// search.
#[inline]
fn forward_neighbour(
    keys: &[u64],
    c: [u64; 3],
    off: [i64; 3],
    nc: [u64; 3],
    periodic: bool,
    cur: &mut usize,
) -> Option<usize> {
    let mut nb = [0u64; 3];
    let mut wrapped = false;
    for k in 0..3 {
        let v = c[k] as i64 + off[k];
        if v < 0 || v >= nc[k] as i64 {
            if !periodic {
                return None;
            }
            nb[k] = v.rem_euclid(nc[k] as i64) as u64;
            wrapped = true;
        } else {
            nb[k] = v as u64;
        }
    }
    let target = cell_key(nb, nc);
    if wrapped {
        return keys.binary_search(&target).ok();
    }
    while *cur < keys.len() && keys[*cur] < target {
        *cur += 1;
    }
    (*cur < keys.len() && keys[*cur] == target).then_some(*cur)
}

/// The 13 forward neighbour-cell offsets (half of the 26).
const HALF_STENCIL: [[i64; 3]; 13] = [
    [1, 0, 0],
    [-1, 1, 0],
    [0, 1, 0],
    [1, 1, 0],
    [-1, -1, 1],
    [0, -1, 1],
    [1, -1, 1],
    [-1, 0, 1],
    [0, 0, 1],
    [1, 0, 1],
    [-1, 1, 1],
    [0, 1, 1],
    [1, 1, 1],
];

fn interacts(
    particles: &ParticleSet,
    domain: Domain,
    range: &impl PairRange,
    i: usize,
    j: usize,
) -> bool {
    let dx = domain.separation(particles.pos[i], particles.pos[j]);
    let (di, dj) = (particles.diameter[i], particles.diameter[j]);
    let c = 0.5 * (di + dj) + range.gap(di, dj);
    dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2] < c * c
}

/// The cell grid of open space over the particles' bounding box: cell side (at least
/// `reach`), cells per axis and the origin.
fn open_grid(pos: &[[f64; 3]], reach: f64) -> (f64, [u64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in pos {
        for k in 0..3 {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    let span = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    // Keep the cell coordinates within 20 bits.
    let h = reach.max(span / 1_000_000.0);
    let mut nc = [0u64; 3];
    for k in 0..3 {
        nc[k] = ((hi[k] - lo[k]) / h).floor() as u64 + 1;
    }
    (h, nc, lo)
}

/// The O(N_p^2) reference: every pair (i < j) with r_ij < r_i + r_j + gap, sorted.
pub fn brute_force_pairs(
    particles: &ParticleSet,
    domain: Domain,
    range: &impl PairRange,
) -> Vec<[u32; 2]> {
    let n = particles.len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            if interacts(particles, domain, range, i, j) {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    /// The branch form of the minimum image equals c - l round(c/l) bit for bit, ties and
    /// far images included.
    #[test]
    fn separation_equals_the_round_form() {
        let l = 3.7;
        let dom = super::Domain::Periodic(l);
        let mut x = 0.123456789f64;
        let mut vals: Vec<f64> = vec![0.5 * l, -0.5 * l, 1.5 * l, -1.5 * l, 0.0, -0.0, l, -l];
        for _ in 0..2000 {
            x = (x * 7919.0 + 0.31).fract();
            vals.push((x - 0.5) * 5.0 * l);
        }
        for v in vals {
            let got = dom.separation([0.0; 3], [v, -v, 0.5 * v]);
            for (g, c) in got.iter().zip([v, -v, 0.5 * v]) {
                let want = c - l * (c / l).round();
                assert_eq!(g.to_bits(), want.to_bits(), "c = {c}");
            }
        }
    }

    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_set(n: usize, box_side: f64, seed: u64) -> ParticleSet {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let pos = (0..n)
            .map(|_| {
                [
                    rng.random::<f64>() * box_side - 0.3 * box_side,
                    rng.random::<f64>() * box_side,
                    rng.random::<f64>() * box_side + 2.0 * box_side,
                ]
            })
            .collect();
        ParticleSet::equal_spheres(pos, 1.0, 1.0).unwrap()
    }

    /// The cell list finds every pair the O(N^2) search finds, interacting and listed (within
    /// the skin), in open and periodic boxes, with coordinates inside and outside the box.
    #[test]
    fn cell_list_equals_brute_force_open_and_periodic() {
        let range = GapFraction(0.25);
        for (n, side, seed) in [
            (300usize, 8.0, 1u64),
            (800, 12.0, 2),
            (50, 3.5, 3),
            (400, 4.0, 4),
        ] {
            let set = random_set(n, side, seed);
            for domain in [Domain::Open, Domain::Periodic(side)] {
                let mut list = PairList::default();
                list.build(&set, domain, &range, 0.1);
                let got = list.interacting_pairs(&set, domain, &range);
                let want = brute_force_pairs(&set, domain, &range);
                assert!(!want.is_empty());
                assert_eq!(got, want, "n={n} side={side} {domain:?}");
                // Each listed pair once.
                let mut all: Vec<_> = list
                    .pairs
                    .iter()
                    .map(|p| [p[0].min(p[1]), p[0].max(p[1])])
                    .collect();
                all.sort_unstable();
                let len = all.len();
                all.dedup();
                assert_eq!(all.len(), len);
                // Listed: exactly the pairs within the range plus the skin.
                let skin_listed: Vec<[u32; 2]> = (0..n)
                    .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                    .filter(|&(i, j)| {
                        let d = domain.separation(set.pos[i], set.pos[j]);
                        let c = 1.0 + range.gap(1.0, 1.0) + 0.1;
                        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < c * c
                    })
                    .map(|(i, j)| [i as u32, j as u32])
                    .collect();
                assert_eq!(all, skin_listed, "n={n} side={side} {domain:?}");
            }
        }
    }

    #[test]
    fn csr_index_lists_every_pair_twice() {
        let set = random_set(200, 6.0, 9);
        let mut list = PairList::default();
        list.build(&set, Domain::Open, &GapFraction(0.25), 0.1);
        assert_eq!(list.entries.len(), 2 * list.pairs.len());
        for p in 0..set.len() {
            for &e in &list.entries[list.start[p] as usize..list.start[p + 1] as usize] {
                assert_eq!(list.pairs[(e / 2) as usize][(e % 2) as usize] as usize, p);
            }
        }
    }
}
