//! Plug in your own controller: a PD law with acceleration feedforward, implemented against the
//! `Controller` trait, races the paper's adaptive law on the ellipse while a 20 kg payload lands at
//! t = 10 s. The PD law knows the nominal mass only; the adaptive one learns.
//!
//! `cargo run --release --example custom_controller`

use omnibot::control::{ControlInput, ControlOutput, Controller, Saturation};
use omnibot::robot::{RobotParams, Vec3, p_transpose_inverse, wrap_angle};
use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

/// U = (Pᵀ)⁻¹·α⁻¹·(B·Z₂ + M₀·(Z̈_r − K_d·ė − K_p·e)): the model (4) inverted with the nominal
/// M₀ = diag(m, m, J), friction ignored.
#[derive(Debug)]
struct PdFeedforward {
    params: RobotParams,
    k_p: Vec3,
    k_d: Vec3,
}

impl Controller for PdFeedforward {
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let r = &input.reference;
        let mut e = input.pose - r.z;
        e.z = wrap_angle(e.z);
        let e_dot = input.twist - r.dz;
        let accel = r.ddz - self.k_d.component_mul(&e_dot) - self.k_p.component_mul(&e);
        let force = self.params.damping_diag().component_mul(&input.twist)
            + self.params.mass_matrix_diag().component_mul(&accel);
        let u = p_transpose_inverse(input.pose.z, self.params.base_radius_m) * force
            / self.params.alpha_n_per_v;
        let (applied, over) = Saturation::Scale.apply(u, self.params.voltage_limit_v);
        ControlOutput {
            applied_v: applied.into(),
            requested_v: u.into(),
            over_limit: over,
        }
    }

    fn kind(&self) -> &'static str {
        "pd+ff"
    }
}

const SCENE: &str = r#"Scene(
    duration_s: 60.0,
    robots: [
        (name: "adaptive", controller: Adaptive(k_hat0: 15.0),
         reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966))),
        // Its controller is replaced below; the scene only needs some controller here.
        (name: "pd", controller: Fixed(m_hat: 35.0, j_hat: 10.0, k_hat: 0.0),
         reference: Ellipse(radii_m: (0.2, 0.3), omega_rad_s: 0.3, heading: Fixed(1.5707963267948966))),
    ],
    events: [(at_s: 10.0, action: SetMass(55.0))],
)"#;

fn main() -> anyhow::Result<()> {
    let scene = Scene::parse(SCENE, "custom controller example")?;
    let mut sim = Sim::new(&scene, PlantChoice::Analytic, None)?;
    sim.set_controller(
        "pd",
        Box::new(PdFeedforward {
            params: RobotParams::PAPER,
            k_p: Vec3::new(16.0, 16.0, 16.0),
            k_d: Vec3::new(8.0, 8.0, 8.0),
        }),
    )?;
    sim.run(&mut |_| {})?;
    println!("robot     controller  rms after 10 s   last-half rms   max |U|");
    for r in sim.summary(0.0).robots {
        let f = &r.figures;
        println!(
            "{:<9} {:<11} {:>10.3} mm   {:>10.3} mm   {:>6.2} V",
            r.name,
            r.controller,
            f.rms_position_error_after_event_m.unwrap_or(f64::NAN) * 1e3,
            f.rms_position_error_last_half_m * 1e3,
            f.max_abs_voltage_v
        );
    }
    Ok(())
}
