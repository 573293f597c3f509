//! Aggregate morphology (paper section 3.2): gyration radius (3.1), fractal dimension from
//! (3.2)-(3.3), solid fraction, and the connected clusters of bonded particles.

use super::neighbour::{Domain, GapFraction, PairList};
use super::params::{DemError, DemParams};
use super::particles::ParticleSet;

/// The gyration radius (3.1), R_g = sqrt(1/N sum |x - x_c|^2) with x_c the centroid (m).
/// Positions must be unwrapped (see [`Clusters::unwrapped`] in a periodic domain).
pub fn gyration_radius(pos: &[[f64; 3]]) -> f64 {
    if pos.is_empty() {
        return 0.0;
    }
    let n = pos.len() as f64;
    let mut c = [0.0; 3];
    for x in pos {
        for k in 0..3 {
            c[k] += x[k];
        }
    }
    for ck in &mut c {
        *ck /= n;
    }
    let s: f64 = pos
        .iter()
        .map(|x| (x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) + (x[2] - c[2]).powi(2))
        .sum();
    (s / n).sqrt()
}

/// The fractal prefactor (3.3), k_f = 0.7321 + 0.8612^(((D_f - 1)/2)^1.95) (Ruan et al. 2020 as
/// printed in the paper).
pub fn fractal_prefactor(d_f: f64) -> f64 {
    0.7321 + 0.8612f64.powf(((d_f - 1.0) / 2.0).max(0.0).powf(1.95))
}

/// The gyration radius (m) that (3.2)-(3.3) give for `n` particles of diameter `dp` and
/// fractal dimension `d_f`: R_g = d_p/2 (N / k_f)^(1/D_f).
pub fn gyration_radius_for(n: usize, d_f: f64, dp: f64) -> f64 {
    0.5 * dp * (n as f64 / fractal_prefactor(d_f)).powf(1.0 / d_f)
}

/// The fractal dimension D_f solving N = k_f(D_f) (2 R_g / d_p)^(D_f) (3.2) with k_f from (3.3),
/// by bisection on 1 <= D_f <= 3.5 (the residual ln k_f + D ln(2R_g/d_p) - ln N increases with D
/// there when 2 R_g > d_p). Errors when no root lies in that range.
pub fn fractal_dimension(n: usize, rg: f64, dp: f64) -> Result<f64, DemError> {
    let x = 2.0 * rg / dp;
    if !(x.is_finite() && x > 1.0) || n < 2 {
        return Err(DemError::InvalidParameter {
            name: "gyration_radius",
            value: rg,
            allowed: "2 R_g > d_p and at least 2 particles for a fractal dimension",
        });
    }
    let g = |d: f64| fractal_prefactor(d).ln() + d * x.ln() - (n as f64).ln();
    let (mut lo, mut hi) = (1.0, 3.5);
    if g(lo) > 0.0 || g(hi) < 0.0 {
        return Err(DemError::InvalidParameter {
            name: "gyration_radius",
            value: rg,
            allowed: "a gyration radius whose (3.2)-(3.3) fractal dimension lies in [1, 3.5]",
        });
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// The diameter of the uniform sphere with gyration radius R_g: 2 sqrt(5/3) R_g (m).
pub fn equivalent_diameter(rg: f64) -> f64 {
    2.0 * (5.0f64 / 3.0).sqrt() * rg
}

/// The solid fraction of `n` spheres of diameter `dp` in the uniform sphere of the same
/// gyration radius (diameter [`equivalent_diameter`]): N (d_p / D)^3.
pub fn solid_fraction(n: usize, rg: f64, dp: f64) -> f64 {
    n as f64 * (dp / equivalent_diameter(rg)).powi(3)
}

/// The solid fraction in the core of an aggregate: the particles whose centres lie within
/// `radius` of the centroid, times V_p, over the sphere's volume (equal spheres, m).
pub fn core_solid_fraction(pos: &[[f64; 3]], dp: f64, radius: f64) -> f64 {
    if pos.is_empty() {
        return 0.0;
    }
    let n = pos.len() as f64;
    let mut c = [0.0; 3];
    for x in pos {
        for k in 0..3 {
            c[k] += x[k] / n;
        }
    }
    let inside = pos
        .iter()
        .filter(|x| {
            (x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) + (x[2] - c[2]).powi(2) < radius * radius
        })
        .count();
    inside as f64 * (dp / (2.0 * radius)).powi(3)
}

/// The surface gap, as a fraction of d_p, below which two particles count as bonded for the
/// parameters' cohesion law: s_max/d_p with van der Waals cohesion, contact (0) otherwise.
pub fn bond_gap_over_dp(params: &DemParams) -> f64 {
    params.cohesion.bond_gap_over_dp(params)
}

/// The bonded pairs (i < j, sorted): surface gap below `bond_gap_over_dp` times the pair's
/// equal-size diameter, found with the cell list.
pub fn clusters_bonds(
    particles: &ParticleSet,
    bond_gap_over_dp: f64,
    domain: Domain,
) -> Vec<[u32; 2]> {
    let range = GapFraction(bond_gap_over_dp);
    let mut list = PairList::default();
    list.build(particles, domain, &range, 0.0);
    list.interacting_pairs(particles, domain, &range)
}

/// Connected clusters of particles in contact or within a bond gap.
#[derive(Clone, Debug, PartialEq)]
pub struct Clusters {
    /// Cluster label of each particle (0 = the largest cluster, then by decreasing size,
    /// ties by smallest member index).
    pub label: Vec<u32>,
    /// Cluster sizes, largest first.
    pub sizes: Vec<usize>,
    /// Positions unwrapped so that every cluster is contiguous (minimum-image bonds followed
    /// from each cluster's first particle); equal to the input in open space.
    pub unwrapped: Vec<[f64; 3]>,
}

impl Clusters {
    /// Size of the largest cluster (0 for no particles).
    pub fn largest(&self) -> usize {
        self.sizes.first().copied().unwrap_or(0)
    }

    /// The unwrapped positions of cluster `label`.
    pub fn positions(&self, label: u32) -> Vec<[f64; 3]> {
        self.label
            .iter()
            .zip(&self.unwrapped)
            .filter(|(l, _)| **l == label)
            .map(|(_, x)| *x)
            .collect()
    }
}

/// The connected components of the graph whose edges join particles with surface gap below
/// `bond_gap_over_dp` times the pair's equal-size diameter (0: contact only), using the cell
/// list (linear in N) and minimum-image distances in a periodic domain.
pub fn clusters(particles: &ParticleSet, bond_gap_over_dp: f64, domain: Domain) -> Clusters {
    let n = particles.len();
    let bonds = clusters_bonds(particles, bond_gap_over_dp, domain);
    // Adjacency (CSR).
    let mut start = vec![0usize; n + 1];
    for b in &bonds {
        start[b[0] as usize + 1] += 1;
        start[b[1] as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut adj = vec![0u32; 2 * bonds.len()];
    let mut fill = start.clone();
    for b in &bonds {
        adj[fill[b[0] as usize]] = b[1];
        fill[b[0] as usize] += 1;
        adj[fill[b[1] as usize]] = b[0];
        fill[b[1] as usize] += 1;
    }
    // Breadth-first search from the lowest unvisited index, unwrapping along bonds.
    let mut raw = vec![u32::MAX; n];
    let mut unwrapped = particles.pos.clone();
    let mut sizes_raw = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for seed in 0..n {
        if raw[seed] != u32::MAX {
            continue;
        }
        let id = sizes_raw.len() as u32;
        raw[seed] = id;
        let mut size = 1;
        queue.push_back(seed);
        while let Some(p) = queue.pop_front() {
            for &q in &adj[start[p]..start[p + 1]] {
                let q = q as usize;
                if raw[q] == u32::MAX {
                    raw[q] = id;
                    size += 1;
                    let d = domain.separation(particles.pos[p], particles.pos[q]);
                    unwrapped[q] = [
                        unwrapped[p][0] + d[0],
                        unwrapped[p][1] + d[1],
                        unwrapped[p][2] + d[2],
                    ];
                    queue.push_back(q);
                }
            }
        }
        sizes_raw.push(size);
    }
    // Relabel by decreasing size (stable: ties keep first-seen order).
    let mut order: Vec<usize> = (0..sizes_raw.len()).collect();
    order.sort_by(|&a, &b| sizes_raw[b].cmp(&sizes_raw[a]).then(a.cmp(&b)));
    let mut new_of = vec![0u32; sizes_raw.len()];
    for (new, &old) in order.iter().enumerate() {
        new_of[old] = new as u32;
    }
    Clusters {
        label: raw.iter().map(|&l| new_of[l as usize]).collect(),
        sizes: order.iter().map(|&o| sizes_raw[o]).collect(),
        unwrapped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gyration_radius_of_a_shell_and_a_pair() {
        // Two points 2a apart: R_g = a.
        assert!((gyration_radius(&[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]) - 1.0).abs() < 1e-15);
        // The 6 vertices of an octahedron at radius 3: R_g = 3.
        let v = [
            [3.0, 0.0, 0.0],
            [-3.0, 0.0, 0.0],
            [0.0, 3.0, 0.0],
            [0.0, -3.0, 0.0],
            [0.0, 0.0, 3.0],
            [0.0, 0.0, -3.0],
        ];
        assert!((gyration_radius(&v) - 3.0).abs() < 1e-15);
    }

    #[test]
    fn fractal_dimension_inverts_3_2_and_matches_the_issue_numbers() {
        for &d in &[1.8, 2.5, 2.94, 3.0] {
            let rg = gyration_radius_for(5484, d, 1.0);
            assert!((fractal_dimension(5484, rg, 1.0).unwrap() - d).abs() < 1e-10);
        }
        // The issue: with (3.3), R_g/d_p = 7.625 gives D_f = 2.99 for N = 5484,
        // and D_f = 2.94 goes with R_g/d_p close to 7.97.
        assert!((fractal_dimension(5484, 7.625, 1.0).unwrap() - 2.99).abs() < 0.005);
        assert!((gyration_radius_for(5484, 2.94, 1.0) - 7.97).abs() < 0.01);
        assert!(fractal_dimension(5484, 0.3, 1.0).is_err());
    }

    #[test]
    fn clusters_of_chains_open_and_periodic() {
        // Two touching chains of 3 and 2, and a single particle; spacing 1.01 d with gap 0.25 d.
        let pos = vec![
            [0.0, 0.0, 0.0],
            [1.01, 0.0, 0.0],
            [2.02, 0.0, 0.0],
            [0.0, 5.0, 0.0],
            [0.0, 6.2, 0.0],
            [5.0, 5.0, 5.0],
        ];
        let set = ParticleSet::equal_spheres(pos, 1.0, 1.0).unwrap();
        let c = clusters(&set, 0.25, Domain::Open);
        assert_eq!(c.sizes, vec![3, 2, 1]);
        assert_eq!(c.label, vec![0, 0, 0, 1, 1, 2]);
        // Contact only: 6.2 - 5.0 = 1.2 > 1 breaks the second chain.
        assert_eq!(clusters(&set, 0.0, Domain::Open).sizes, vec![1; 6]);
        // Periodic: a pair across the boundary of a box of side 10 is one cluster, unwrapped.
        let set = ParticleSet::equal_spheres(
            vec![[0.2, 1.0, 1.0], [9.5, 1.0, 1.0], [5.0, 5.0, 5.0]],
            1.0,
            1.0,
        )
        .unwrap();
        let c = clusters(&set, 0.25, Domain::Periodic(10.0));
        assert_eq!(c.sizes, vec![2, 1]);
        let p = c.positions(0);
        assert!((gyration_radius(&p) - 0.35).abs() < 1e-12);
    }
}
