//! The composite estimator finds the mass and inertia it was not told, and then a payload, where
//! the paper's laws do not (issue 13, item 3): `assets/scenes/adaptation.ron` on the analytic plant
//! and on Rapier contact wheels.

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

const SCENE: &str = include_str!("../../assets/scenes/adaptation.ron");

struct Robot {
    /// (t, m̂, Ĵ, true m, true J)
    estimates: Vec<(f64, f64, f64, f64, f64)>,
    /// Sum of squared position errors and count after the payload (t ≥ 60 s).
    after: (f64, usize),
}

fn run(plant: PlantChoice) -> Vec<Robot> {
    let scene = Scene::parse(SCENE, "adaptation.ron").unwrap();
    let mut sim = Sim::new(&scene, plant, None).unwrap();
    let mut robots: Vec<Robot> = (0..2)
        .map(|_| Robot {
            estimates: Vec::new(),
            after: (0.0, 0),
        })
        .collect();
    sim.run(&mut |r| {
        let robot = &mut robots[r.robot];
        let e = r.estimates.unwrap();
        robot
            .estimates
            .push((r.t_s, e.m_hat_kg, e.j_hat_kg_m2, r.mass_kg, r.inertia_kg_m2));
        if r.t_s >= 60.0 {
            robot.after.0 += r.error.xy().norm_squared();
            robot.after.1 += 1;
        }
    })
    .unwrap();
    robots
}

fn at(r: &Robot, t: f64) -> (f64, f64, f64, f64, f64) {
    *r.estimates
        .iter()
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        .unwrap()
}

#[test]
fn the_composite_law_finds_mass_inertia_and_a_payload_on_both_plants() {
    for plant in [PlantChoice::Analytic, PlantChoice::Rapier] {
        let robots = run(plant);
        let (composite, paper) = (&robots[0], &robots[1]);
        let (_, m, j, m_true, j_true) = at(composite, 50.0);
        assert!(
            (m - m_true).abs() < 0.05 * m_true,
            "{plant:?}: m̂ {m} of {m_true} kg at 50 s"
        );
        assert!(
            (j - j_true).abs() < 0.10 * j_true,
            "{plant:?}: Ĵ {j} of {j_true} at 50 s"
        );
        let (_, m, _, m_true, _) = at(composite, 110.0);
        assert!((m_true - 55.0).abs() < 1e-9);
        assert!(
            (m - 55.0).abs() < 0.05 * 55.0,
            "{plant:?}: m̂ {m} kg at 110 s"
        );
        // The paper's laws stay far from the truth on the same motion.
        let (_, m, ..) = at(paper, 110.0);
        assert!(m < 0.6 * 55.0, "{plant:?}: the paper's m̂ reached {m} kg");
        let rms = |r: &Robot| (r.after.0 / r.after.1 as f64).sqrt();
        assert!(
            rms(composite) <= rms(paper),
            "{plant:?}: after the payload {:.3} mm against the paper law's {:.3} mm",
            1e3 * rms(composite),
            1e3 * rms(paper)
        );
    }
}
