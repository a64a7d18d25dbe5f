//! An hour of random goals and payload changes: with the shipped defaults k̂ stays well inside its
//! bound and tracking is as good as under the paper's law (14), whose k̂ only ever rises and has
//! reached its 100 N bound by then (issue 13, item 2).

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

/// A seeded session: a new goal every 6–14 s within ±1.5 m, and now and then a 10 kg box put on
/// or taken off (at most four on board).
fn soak(duration_s: f64, controller: &str) -> Scene {
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    let mut uniform = |lo: f64, hi: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut events, mut t, mut on) = (Vec::new(), 2.0, 0);
    while t < duration_s - 5.0 {
        let (x, y, th) = (uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(-3.0, 3.0));
        events.push(format!(
            "(at_s: {t:.1}, action: NewGoal(pose: (x: {x:.3}, y: {y:.3}, theta: {th:.3})))"
        ));
        if uniform(0.0, 1.0) < 0.15 {
            let put = on == 0 || (on < 4 && uniform(0.0, 1.0) < 0.5);
            let sign = if put { 1.0 } else { -1.0 };
            on += if put { 1 } else { -1 };
            events.push(format!(
                "(at_s: {:.1}, action: AddPayload(mass_kg: {}, inertia_kg_m2: {}))",
                t + 3.0,
                10.0 * sign,
                0.4 * sign
            ));
        }
        t += uniform(6.0, 14.0);
    }
    let text = format!(
        r#"Scene(name: "soak",
            plant: Analytic(friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)),
            duration_s: {duration_s}, record_rate_hz: 10.0,
            robots: [(name: "robot", controller: {controller})],
            events: [{}])"#,
        events.join(", ")
    );
    Scene::parse(&text, "soak.ron").unwrap()
}

struct Soak {
    max_k_hat_n: f64,
    /// RMS position error over the last ten minutes (m).
    last_rms_m: f64,
}

fn run(scene: &Scene) -> Soak {
    let mut sim = Sim::new(scene, PlantChoice::Scene, None).unwrap();
    let end = sim.duration_s();
    let (mut k_max, mut sq, mut n) = (0.0f64, 0.0, 0usize);
    sim.run(&mut |r| {
        if let Some(e) = r.estimates {
            k_max = k_max.max(e.k_hat_n);
        }
        if r.t_s >= end - 600.0 {
            sq += r.error.xy().norm_squared();
            n += 1;
        }
    })
    .unwrap();
    Soak {
        max_k_hat_n: k_max,
        last_rms_m: (sq / n as f64).sqrt(),
    }
}

#[test]
fn an_hour_of_goals_and_payloads_keeps_k_hat_bounded_and_tracking_intact() {
    let shipped = run(&soak(3600.0, "Adaptive(k_hat0: 15.0)"));
    let paper = run(&soak(3600.0, "Adaptive(k_hat0: 15.0, tau_k: None)"));
    eprintln!(
        "max k̂: shipped {:.1} N, paper {:.1} N; last ten minutes' RMS {:.3} / {:.3} mm",
        shipped.max_k_hat_n,
        paper.max_k_hat_n,
        1e3 * shipped.last_rms_m,
        1e3 * paper.last_rms_m
    );
    assert!(
        shipped.max_k_hat_n < 40.0,
        "k̂ reached {:.1} N",
        shipped.max_k_hat_n
    );
    // The session is hard enough to matter: the paper's law (14) winds k̂ up to its bound.
    assert!(
        paper.max_k_hat_n > 90.0,
        "paper's k̂ only {:.1} N",
        paper.max_k_hat_n
    );
    assert!(
        shipped.last_rms_m < 1.1 * paper.last_rms_m,
        "last ten minutes: {:.2} mm against the paper law's {:.2} mm",
        1e3 * shipped.last_rms_m,
        1e3 * paper.last_rms_m
    );
}
