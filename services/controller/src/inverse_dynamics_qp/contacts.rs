//! The feet in contact this tick and their friction bases `beta_c` (eq 23): each contact force
//! is `f_c = beta_c rho_c`, `m` unit basis vectors inscribed in the friction cone.

use super::error::InverseDynamicsQpSolveError;
use super::io::FootInput;
use crate::friction_cone::friction_pyramid_basis;
use nalgebra::Vector3;

/// Buffers for every foot, refilled by [`Self::update`].
pub(super) struct Contacts {
    /// Basis vectors per foot (`m`).
    nb: usize,
    /// Friction basis of each foot (m per foot), world frame; valid for the feet in contact.
    basis: Vec<Vector3<f64>>,
    /// Which foot each contact slot is (the feet in contact, in order).
    feet: Vec<usize>,
}

impl Contacts {
    pub fn new(feet: usize, nb: usize) -> Self {
        Self { nb, basis: vec![Vector3::zeros(); feet * nb], feet: Vec::with_capacity(feet) }
    }

    /// Takes the feet in contact from `feet` and builds their bases for friction coefficient
    /// `mu`.
    pub fn update(&mut self, feet: &[FootInput], mu: f64) -> Result<(), InverseDynamicsQpSolveError> {
        let nb = self.nb;
        self.feet.clear();
        for (i, foot) in feet.iter().enumerate() {
            if foot.in_contact {
                let ok = friction_pyramid_basis(&foot.contact_normal_world, mu, &mut self.basis[i * nb..(i + 1) * nb]);
                if !ok {
                    return Err(InverseDynamicsQpSolveError::BadContactNormal { foot: i });
                }
                self.feet.push(i);
            }
        }
        Ok(())
    }

    /// The feet in contact, in slot order (slot `s` owns `rho[s * m..(s + 1) * m]`).
    pub fn feet(&self) -> &[usize] {
        &self.feet
    }

    /// Basis vector `k` of foot `foot`, world frame.
    pub fn basis(&self, foot: usize, k: usize) -> Vector3<f64> {
        self.basis[foot * self.nb + k]
    }
}
