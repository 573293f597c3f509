//! The particle state, owned by the caller, as a structure of arrays (paper eqs 2.4-2.6).

use super::params::DemError;
use serde::{Deserialize, Serialize};

/// Spheres' state and properties, one entry per particle in every array.
///
/// Sizes and masses are per particle, so polydisperse sets are representable; the paper's
/// particles are equal ([`ParticleSet::equal_spheres`]). Positions are never wrapped into a
/// periodic box by the solver: it uses minimum-image distances, so a caller may keep unwrapped
/// trajectories.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParticleSet {
    /// Centre positions x_p, m.
    pub pos: Vec<[f64; 3]>,
    /// Velocities v_p, m/s.
    pub vel: Vec<[f64; 3]>,
    /// Angular velocities omega_p, rad/s.
    pub omega: Vec<[f64; 3]>,
    /// Held particles do not move (their state is left as it is) but still feel forces.
    pub held: Vec<bool>,
    /// Diameters d_p, m.
    pub diameter: Vec<f64>,
    /// Masses m_p = rho_p pi d_p^3 / 6, kg.
    pub mass: Vec<f64>,
    /// Moments of inertia I_p = m_p d_p^2 / 10, kg m^2.
    pub inertia: Vec<f64>,
}

impl ParticleSet {
    /// Equal spheres of diameter `diameter` (m) and density `density` (kg/m^3) at rest at `positions`.
    pub fn equal_spheres(
        positions: Vec<[f64; 3]>,
        diameter: f64,
        density: f64,
    ) -> Result<Self, DemError> {
        if !(diameter.is_finite() && diameter > 0.0) {
            return Err(DemError::InvalidParameter {
                name: "diameter",
                value: diameter,
                allowed: "d_p > 0 m",
            });
        }
        if !(density.is_finite() && density > 0.0) {
            return Err(DemError::InvalidParameter {
                name: "density",
                value: density,
                allowed: "rho_p > 0 kg/m^3",
            });
        }
        let n = positions.len();
        let m = sphere_mass(diameter, density);
        let set = ParticleSet {
            pos: positions,
            vel: vec![[0.0; 3]; n],
            omega: vec![[0.0; 3]; n],
            held: vec![false; n],
            diameter: vec![diameter; n],
            mass: vec![m; n],
            inertia: vec![m * diameter * diameter / 10.0; n],
        };
        set.validate()?;
        Ok(set)
    }

    /// Appends one sphere at rest.
    pub fn push_sphere(&mut self, pos: [f64; 3], diameter: f64, density: f64) {
        let m = sphere_mass(diameter, density);
        self.pos.push(pos);
        self.vel.push([0.0; 3]);
        self.omega.push([0.0; 3]);
        self.held.push(false);
        self.diameter.push(diameter);
        self.mass.push(m);
        self.inertia.push(m * diameter * diameter / 10.0);
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Checks that every array has one entry per particle and every value is finite and physical.
    pub fn validate(&self) -> Result<(), DemError> {
        let n = self.pos.len();
        let lens = [
            ("vel", self.vel.len()),
            ("omega", self.omega.len()),
            ("held", self.held.len()),
            ("diameter", self.diameter.len()),
            ("mass", self.mass.len()),
            ("inertia", self.inertia.len()),
        ];
        for (name, len) in lens {
            if len != n {
                return Err(DemError::InvalidParticles(format!(
                    "`{name}` has {len} entries but `pos` has {n}"
                )));
            }
        }
        if n > u32::MAX as usize / 2 {
            return Err(DemError::InvalidParticles(format!(
                "{n} particles: at most 2^31"
            )));
        }
        for i in 0..n {
            let ok_vec = |v: &[f64; 3]| v.iter().all(|c| c.is_finite());
            if !ok_vec(&self.pos[i]) || !ok_vec(&self.vel[i]) || !ok_vec(&self.omega[i]) {
                return Err(DemError::InvalidParticles(format!(
                    "particle {i} has a non-finite position, velocity or angular velocity"
                )));
            }
            for (name, v) in [
                ("diameter", self.diameter[i]),
                ("mass", self.mass[i]),
                ("inertia", self.inertia[i]),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(DemError::InvalidParticles(format!(
                        "particle {i}: {name} = {v:e} must be positive"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Total linear momentum sum m v, kg m/s.
    pub fn momentum(&self) -> [f64; 3] {
        let mut p = [0.0; 3];
        for (v, m) in self.vel.iter().zip(&self.mass) {
            for k in 0..3 {
                p[k] += m * v[k];
            }
        }
        p
    }

    /// Total angular momentum about `origin`: sum m (x - origin) x v + I omega, kg m^2/s.
    pub fn angular_momentum(&self, origin: [f64; 3]) -> [f64; 3] {
        let mut l = [0.0; 3];
        for i in 0..self.len() {
            let r = sub(self.pos[i], origin);
            let c = cross(r, self.vel[i]);
            for k in 0..3 {
                l[k] += self.mass[i] * c[k] + self.inertia[i] * self.omega[i][k];
            }
        }
        l
    }

    /// Translational plus rotational kinetic energy, J.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * dot(self.vel[i], self.vel[i])
                + 0.5 * self.inertia[i] * dot(self.omega[i], self.omega[i]);
        }
        e
    }

    /// Centre of mass, m (unwrapped positions).
    pub fn centre_of_mass(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        let mut mt = 0.0;
        for (x, m) in self.pos.iter().zip(&self.mass) {
            for k in 0..3 {
                c[k] += m * x[k];
            }
            mt += m;
        }
        if mt > 0.0 {
            for ck in &mut c {
                *ck /= mt;
            }
        }
        c
    }
}

/// Mass of a sphere, rho pi d^3 / 6.
pub fn sphere_mass(diameter: f64, density: f64) -> f64 {
    density * std::f64::consts::PI * diameter.powi(3) / 6.0
}

#[inline(always)]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_spheres_have_paper_mass_and_inertia() {
        let s = ParticleSet::equal_spheres(vec![[0.0; 3]; 2], 20e-6, 2650.0).unwrap();
        let m = 2650.0 * std::f64::consts::PI * 8e-15 / 6.0;
        assert!((s.mass[0] - m).abs() < 1e-25);
        assert!((s.inertia[1] - m * 4e-10 / 10.0).abs() < 1e-35);
    }

    #[test]
    fn inconsistent_lengths_are_reported() {
        let mut s = ParticleSet::equal_spheres(vec![[0.0; 3]; 2], 1.0, 1.0).unwrap();
        s.held.pop();
        let msg = s.validate().unwrap_err().to_string();
        assert!(msg.contains("`held` has 1 entries"), "{msg}");
    }
}
