//! The subreflector on its six struts (realistic profile): the state that ties geometry,
//! statics, compliance and wind together for [`super::Assembly`].
//!
//! Every step: the wind's gust advances; the strut forces balance weight (and ice) and wind at
//! the current pose ([`super::statics`]), and each jack carries minus its strut's force; after
//! the jacks have moved, each strut is its jack's travel shortened by its force over the
//! stiffness in series ([`super::statics::ComplianceParams`]), and the forward kinematics finds
//! the pose from the last one ([`super::geometry::solve_pose`]).
//!
//! Speed: the inverse Jacobian is kept and refreshed only when the pose has moved more than
//! [`J_REFRESH_M`] (or [`J_REFRESH_RAD`]) since it was computed. The forward kinematics stays
//! exact (its residual decides when it has converged; a stale Jacobian costs a step, not
//! accuracy); the statics uses the kept Jacobian, whose directions differ from the exact ones
//! by at most 0.1 mm / 1.5 m = 7·10⁻⁵, i.e. a few newtons of a z jack's 35 kN.

use nalgebra::{Matrix6, Vector3};
use rand_pcg::Pcg64Mcg;

use super::config::AssemblyParams;
use super::geometry::{small_angle_pose, solve_pose, StrutPose, Struts};
use super::gravity;
use super::statics::{strut_forces_n, ExternalLoads};
use super::wind::Wind;
use super::JACKS;

/// The kept inverse Jacobian is refreshed when the pose has translated this far \[m\] ...
pub const J_REFRESH_M: f64 = 1e-4;
/// ... or turned this far \[rad\] since it was computed.
pub const J_REFRESH_RAD: f64 = 1e-4;

/// What the survey is done under: calm and ice-free (the table knows no wind and no ice).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditions {
    /// Include the wind.
    pub wind: bool,
    /// Include the ice load (if the parameters ask for it).
    pub ice: bool,
}

impl Conditions {
    /// Operation: wind, and ice if configured.
    pub const OPERATING: Conditions = Conditions {
        wind: true,
        ice: true,
    };
    /// The survey's: calm, no ice.
    pub const SURVEY: Conditions = Conditions {
        wind: false,
        ice: false,
    };
}

/// The six struts carrying the platform, its pose and loads.
#[derive(Clone, Debug)]
pub struct Mount {
    struts: Struts,
    compliance_m_per_n: f64,
    pose: StrutPose,
    j_inv: Matrix6<f64>,
    j_pose: StrutPose,
    forces_n: [f64; JACKS],
    weight_n: f64,
    ice_n: f64,
    centre_of_gravity_m: Vector3<f64>,
    centre_of_pressure_m: Vector3<f64>,
    wind: Wind,
    fk_steps: u64,
}

impl Mount {
    /// The mount of `params` at the nominal pose, gusts from `wind_rng`.
    pub fn new(
        params: &AssemblyParams,
        weight_n: f64,
        ice_n: f64,
        subreflector_diameter_m: f64,
        wind_rng: Pcg64Mcg,
    ) -> Self {
        let r = &params.realistic;
        let struts = Struts::new(&r.geometry);
        let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let pose = StrutPose::NOMINAL;
        // validated: the mount is regular at the nominal pose
        let j_inv = struts
            .jacobian(&pose)
            .try_inverse()
            .unwrap_or_else(Matrix6::identity);
        Self {
            struts,
            compliance_m_per_n: r.compliance.m_per_n(),
            pose,
            j_inv,
            j_pose: pose,
            forces_n: [0.0; JACKS],
            weight_n,
            ice_n,
            centre_of_gravity_m: v(r.geometry.centre_of_gravity_m),
            centre_of_pressure_m: v(r.geometry.centre_of_pressure_m),
            wind: Wind::new(r.wind, subreflector_diameter_m, wind_rng),
            fk_steps: 0,
        }
    }

    /// The pose now.
    pub fn pose(&self) -> &StrutPose {
        &self.pose
    }

    /// The strut forces of the last [`Mount::update_forces`] \[N\] (positive in compression).
    pub fn forces_n(&self) -> [f64; JACKS] {
        self.forces_n
    }

    /// The wind.
    pub fn wind(&self) -> &Wind {
        &self.wind
    }

    /// The struts.
    pub fn struts(&self) -> &Struts {
        &self.struts
    }

    /// Newton steps of the forward kinematics so far.
    pub fn fk_steps(&self) -> u64 {
        self.fk_steps
    }

    /// Advances the wind's gust by `dt_s`.
    pub fn advance_wind(&mut self, dt_s: f64) {
        self.wind.step(dt_s);
    }

    fn refresh_jacobian(&mut self) {
        let moved = (self.pose.translation_m - self.j_pose.translation_m).amax();
        let turned = self.pose.rotation.angle_to(&self.j_pose.rotation);
        if moved > J_REFRESH_M || turned > J_REFRESH_RAD {
            if let Some(inv) = self.struts.jacobian(&self.pose).try_inverse() {
                self.j_inv = inv;
                self.j_pose = self.pose;
            }
        }
    }

    fn loads(&self, elevation_deg: f64, ring_rad: f64, when: Conditions) -> ExternalLoads {
        let ice = if when.ice { self.ice_n } else { 0.0 };
        let g = gravity::components(self.weight_n + ice, elevation_deg);
        let wind = if when.wind {
            let w = self.wind.force_n(elevation_deg);
            Vector3::new(w[0], w[1], w[2])
        } else {
            Vector3::zeros()
        };
        ExternalLoads {
            weight_n: Vector3::new(g.x_n, g.y_n, g.z_n),
            centre_of_gravity_m: self.centre_of_gravity_m,
            wind_n: wind,
            centre_of_pressure_m: self.centre_of_pressure_m,
            ring_rad,
        }
    }

    /// Solves the strut forces at the current pose (operating conditions) and returns each
    /// jack's load along its travel, `−f` \[N\].
    pub fn update_forces(&mut self, elevation_deg: f64, ring_rad: f64) -> [f64; JACKS] {
        self.refresh_jacobian();
        let w = self
            .loads(elevation_deg, ring_rad, Conditions::OPERATING)
            .wrench(&self.pose);
        self.forces_n = strut_forces_n(&self.j_inv, &w);
        self.forces_n.map(|f| -f)
    }

    /// Strut extensions for jack travels `travel_m` under forces `forces_n`: each strut is its
    /// jack shortened by its force over the stiffness in series [m].
    fn extensions(&self, travel_m: &[f64; JACKS], forces_n: &[f64; JACKS]) -> [f64; JACKS] {
        core::array::from_fn(|i| travel_m[i] - forces_n[i] * self.compliance_m_per_n)
    }

    /// The pose after the jacks moved to `travel_m` (forward kinematics from the last pose
    /// under the forces of this step).
    pub fn update_pose(&mut self, travel_m: &[f64; JACKS]) {
        let ext = self.extensions(travel_m, &self.forces_n);
        let (pose, steps) = solve_pose(&self.struts, &ext, &self.pose, &mut self.j_inv);
        self.pose = pose;
        self.fk_steps += steps as u64;
    }

    /// The static equilibrium with the jacks at `travel_m` under `when` at `elevation_deg` and
    /// the ring at `ring_rad`: pose and strut forces (fixed point: forces at the pose, pose
    /// from the forces; converged to the forward kinematics' tolerance in a few rounds).
    pub fn static_pose(
        &self,
        travel_m: &[f64; JACKS],
        elevation_deg: f64,
        ring_rad: f64,
        when: Conditions,
    ) -> (StrutPose, [f64; JACKS]) {
        let loads = self.loads(elevation_deg, ring_rad, when);
        let mut pose = self.pose;
        let mut j_inv = self.j_inv;
        let mut forces = [0.0; JACKS];
        for _ in 0..6 {
            if let Some(inv) = self.struts.jacobian(&pose).try_inverse() {
                j_inv = inv;
            }
            forces = strut_forces_n(&j_inv, &loads.wrench(&pose));
            let ext = self.extensions(travel_m, &forces);
            let (next, _) = solve_pose(&self.struts, &ext, &pose, &mut j_inv);
            let moved = (next.translation_m - pose.translation_m).amax();
            pose = next;
            if moved < 1e-12 {
                break;
            }
        }
        (pose, forces)
    }

    /// Places the platform at `pose` in static equilibrium (operating conditions without the
    /// gust's effect beyond its present value) and returns the jack travels that hold it
    /// there and the jacks' loads (`−f`).
    pub fn place(
        &mut self,
        pose: StrutPose,
        elevation_deg: f64,
        ring_rad: f64,
    ) -> ([f64; JACKS], [f64; JACKS]) {
        self.pose = pose;
        self.j_pose = pose;
        if let Some(inv) = self.struts.jacobian(&pose).try_inverse() {
            self.j_inv = inv;
        }
        let w = self
            .loads(elevation_deg, ring_rad, Conditions::OPERATING)
            .wrench(&pose);
        self.forces_n = strut_forces_n(&self.j_inv, &w);
        let ext = self.struts.extensions_m(&pose);
        let travel = core::array::from_fn(|i| ext[i] + self.forces_n[i] * self.compliance_m_per_n);
        (travel, self.forces_n.map(|f| -f))
    }

    /// Places the jacks at `travel_m` and the platform where they put it (static equilibrium,
    /// operating conditions); returns the jacks' loads.
    pub fn place_travels(
        &mut self,
        travel_m: &[f64; JACKS],
        elevation_deg: f64,
        ring_rad: f64,
    ) -> [f64; JACKS] {
        let (pose, forces) =
            self.static_pose(travel_m, elevation_deg, ring_rad, Conditions::OPERATING);
        self.pose = pose;
        self.j_pose = pose;
        if let Some(inv) = self.struts.jacobian(&pose).try_inverse() {
            self.j_inv = inv;
        }
        self.forces_n = forces;
        forces.map(|f| -f)
    }

    /// The error of the firmware's small-angle map `(x, y, z)` \[m\]: what it makes of the
    /// struts' extensions now minus the exact pose.
    pub fn kinematics_error_m(&self) -> (f64, f64, f64) {
        let ext = self.struts.extensions_m(&self.pose);
        let (x, y, z) = small_angle_pose(&ext);
        let t = self.pose.translation_m;
        (x - t[0], y - t[1], z - t[2])
    }
}
