//! The composite estimate stays physically plausible through transients — a start far off the
//! path, shoves, slip on ice, payloads put on and taken off — on every plant, and still finds the
//! mass and inertia (docs/model.md, "Estimates that survive transients"). Every control tick is
//! recorded: m̂/m and Ĵ/J must stay within [0.5, 2] after the first second.

use omnibot::scene::Scene;
use omnibot::sim::{PlantChoice, Sim};

const FRICTION: &str = "friction: Coulomb(wheel_n: 5.0, transverse_n: 5.0, smoothing_mps: 0.005)";

/// A composite robot told m/2 and J/2 on a figure-eight of 1.0 × 0.6 m at 0.2 rad/s, heading
/// along the path, on `plant` ("analytic", "contact", "rollers"), from `start`, with `events`.
fn scene(plant: &str, zones: &str, start: &str, events: &str, duration_s: f64) -> Scene {
    let plant = match plant {
        "analytic" => format!("Analytic({FRICTION})"),
        "contact" => format!("Rapier(wheels: Contact, {FRICTION}{zones})"),
        _ => format!("Rapier(wheels: Rollers, {FRICTION}{zones})"),
    };
    let text = format!(
        "Scene(plant: {plant}, duration_s: {duration_s}, record_rate_hz: 1000.0, robots: [(\
         start: {start}, controller: Adaptive(estimator: Composite, m_hat0: 17.5, j_hat0: 5.0), \
         reference: FigureEight(size_m: (1.0, 0.6), omega_rad_s: 0.2, heading: Tangent(0.0)))], \
         events: [{events}])"
    );
    Scene::parse(&text, "test.ron").unwrap()
}

/// (t, m̂, Ĵ, m, J) at every control tick.
fn estimates(scene: &Scene) -> Vec<[f64; 5]> {
    let mut sim = Sim::new(scene, PlantChoice::Scene, None).unwrap();
    let mut out = Vec::new();
    sim.run(&mut |r| {
        let e = r.estimates.unwrap();
        out.push([r.t_s, e.m_hat_kg, e.j_hat_kg_m2, r.mass_kg, r.inertia_kg_m2]);
    })
    .unwrap();
    out
}

fn plausible(rows: &[[f64; 5]], what: &str) {
    for &[t, m_hat, j_hat, m, j] in rows.iter().filter(|r| r[0] >= 1.0) {
        let (rm, rj) = (m_hat / m, j_hat / j);
        assert!(
            (0.5..=2.0).contains(&rm) && (0.5..=2.0).contains(&rj),
            "{what}: at {t:.3} s m̂ = {m_hat:.2} kg (m = {m}), Ĵ = {j_hat:.2} kg·m² (J = {j})"
        );
    }
}

fn at(rows: &[[f64; 5]], t_s: f64) -> [f64; 5] {
    *rows
        .iter()
        .min_by(|a, b| (a[0] - t_s).abs().total_cmp(&(b[0] - t_s).abs()))
        .unwrap()
}

fn identified(rows: &[[f64; 5]], t_s: f64, what: &str) {
    let [_, m_hat, j_hat, m, j] = at(rows, t_s);
    assert!(
        (m_hat / m - 1.0).abs() <= 0.05 && (j_hat / j - 1.0).abs() <= 0.10,
        "{what}: at {t_s} s m̂ = {m_hat:.2} kg (m = {m}), Ĵ = {j_hat:.2} (J = {j})"
    );
}

const ORIGIN: &str = "(x: 0.0, y: 0.0, theta: 0.0)";

/// Two shoves of 60 N·s or more: plain least squares took m̂ to its 1 kg bound within 10 ms.
#[test]
fn shoves_leave_the_estimates_plausible_and_the_mass_found_on_every_plant() {
    let shoves = "(at_s: 20.0, action: Push(impulse_n_s: (60.0, 20.0))), \
                  (at_s: 35.0, action: Push(impulse_n_s: (-40.0, 50.0)))";
    for plant in ["analytic", "contact", "rollers"] {
        let rows = estimates(&scene(plant, "", ORIGIN, shoves, 50.0));
        let what = format!("shoves on {plant}");
        plausible(&rows, &what);
        identified(&rows, 50.0, &what);
    }
}

/// Ice (μ = 0.05) on half the path: the wheels slip and the voltages saturate; plain least squares
/// let m̂ reach 2.7 m and Ĵ 3.2 J.
#[test]
fn slip_on_ice_leaves_the_estimates_plausible() {
    let ice = ", zones: [(min_m: (0.3, -0.5), max_m: (1.2, 0.5), mu: 0.05)]";
    for plant in ["contact", "rollers"] {
        let rows = estimates(&scene(plant, ice, ORIGIN, "", 40.0));
        plausible(&rows, &format!("ice on {plant}"));
    }
}

/// A start 1.8 m off the path (saturated for seconds), then the figure-eight: m̂ within 5 % and Ĵ
/// within 10 % by 50 s.
#[test]
fn a_start_far_off_the_path_and_the_mass_found_by_50_s() {
    for plant in ["analytic", "contact", "rollers"] {
        let rows = estimates(&scene(plant, "", "(x: 1.5, y: -1.0, theta: 2.5)", "", 50.0));
        let what = format!("far start on {plant}");
        plausible(&rows, &what);
        identified(&rows, 50.0, &what);
    }
}

/// A 20 kg payload at 20 s: the new mass within 5 % 50 s later, through the jump.
#[test]
fn a_payload_is_found_within_50_s() {
    let payload = "(at_s: 20.0, action: AddPayload(mass_kg: 20.0, inertia_kg_m2: 0.8))";
    for plant in ["analytic", "contact"] {
        let rows = estimates(&scene(plant, "", ORIGIN, payload, 70.0));
        let what = format!("payload on {plant}");
        plausible(&rows, &what);
        identified(&rows, 70.0, &what);
    }
}
