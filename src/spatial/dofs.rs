//! Which vehicle degrees of freedom the resolver may command.
//!
//! The vehicle's body-frame velocity is Fossen's `nu = [u v w p q r]` (surge,
//! sway, heave, roll, pitch and yaw rates; m/s, rad/s, body frame `{b}`). A fully
//! actuated vehicle such as the BlueROV2 Heavy commands all six; a vehicle with
//! passive (hydrostatically stable) roll and pitch commands surge, sway, heave
//! and yaw only. The selected components, in `nu` order, are the first entries
//! of the system velocity `zeta = [nu_sel; q']` of [`crate::spatial::kinematics`].

use crate::error::{Error, Result};

/// One component of the body-frame velocity `nu` (Fossen's notation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dof {
    /// `u`, along body x (forward), m/s.
    Surge = 0,
    /// `v`, along body y (starboard), m/s.
    Sway = 1,
    /// `w`, along body z (down), m/s.
    Heave = 2,
    /// `p`, about body x, rad/s.
    Roll = 3,
    /// `q`, about body y, rad/s.
    Pitch = 4,
    /// `r`, about body z, rad/s.
    Yaw = 5,
}

impl Dof {
    /// Every component, in `nu` order.
    pub const ALL: [Dof; 6] = [
        Dof::Surge,
        Dof::Sway,
        Dof::Heave,
        Dof::Roll,
        Dof::Pitch,
        Dof::Yaw,
    ];

    /// Index of the component in `nu` (0..6).
    pub fn index(self) -> usize {
        self as usize
    }

    /// `true` for `p`, `q`, `r`.
    pub fn is_angular(self) -> bool {
        self.index() >= 3
    }

    /// The component's name (`surge`, `sway`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Dof::Surge => "surge",
            Dof::Sway => "sway",
            Dof::Heave => "heave",
            Dof::Roll => "roll",
            Dof::Pitch => "pitch",
            Dof::Yaw => "yaw",
        }
    }
}

/// A selection of the components of `nu`, always kept in `nu` order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VehicleDofs {
    mask: u8,
}

impl Default for VehicleDofs {
    /// All six (a fully actuated vehicle such as the BlueROV2 Heavy).
    fn default() -> Self {
        VehicleDofs::all()
    }
}

impl VehicleDofs {
    /// All six components.
    pub fn all() -> Self {
        VehicleDofs { mask: 0b11_1111 }
    }

    /// Surge, sway, heave and yaw: a vehicle with passive roll and pitch.
    pub fn xyz_yaw() -> Self {
        VehicleDofs { mask: 0b10_0111 }
    }

    /// Surge, sway and yaw: the planar vehicle of the paper's Sec. 4.
    pub fn planar() -> Self {
        VehicleDofs { mask: 0b10_0011 }
    }

    /// The components in `dofs` (any order, no repeats). An empty selection is
    /// allowed (a manipulator on a vehicle that holds station by itself).
    pub fn new(dofs: &[Dof]) -> Result<Self> {
        let mut mask = 0u8;
        for d in dofs {
            let bit = 1u8 << d.index();
            if mask & bit != 0 {
                return Err(Error::invalid(
                    "vehicle_dofs",
                    format!("`{}` is selected twice", d.name()),
                ));
            }
            mask |= bit;
        }
        Ok(VehicleDofs { mask })
    }

    /// Whether `d` is selected.
    pub fn contains(self, d: Dof) -> bool {
        self.mask & (1 << d.index()) != 0
    }

    /// Number of selected components `u` (0..=6).
    pub fn count(self) -> usize {
        self.mask.count_ones() as usize
    }

    /// The selected components, in `nu` order.
    pub fn iter(self) -> impl Iterator<Item = Dof> {
        Dof::ALL.into_iter().filter(move |d| self.contains(*d))
    }
}
