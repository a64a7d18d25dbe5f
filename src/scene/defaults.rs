//! Default values of scene fields (serde `default = ..`).

pub fn dt_s() -> f64 {
    0.001
}
pub fn control_rate_hz() -> f64 {
    1000.0
}
pub fn record_rate_hz() -> f64 {
    100.0
}
pub fn friction_n() -> f64 {
    5.0
}
pub fn smoothing_mps() -> f64 {
    0.005
}
use crate::control::{AdaptOptions, Gains};
pub fn k_p() -> [f64; 3] {
    Gains::default().k_p.into()
}
pub fn k() -> [f64; 3] {
    Gains::default().k.into()
}
pub fn lambda() -> f64 {
    AdaptOptions::default().lambda_m
}
pub fn m_range() -> (f64, f64) {
    AdaptOptions::default().m_range_kg
}
pub fn j_range() -> (f64, f64) {
    AdaptOptions::default().j_range_kg_m2
}
/// τ_k of the shipped controller: k̂ stays under √3/0.05 = 34.6 N in any session.
pub fn tau_k() -> Option<f64> {
    Some(0.05)
}
pub fn k_range() -> (f64, f64) {
    AdaptOptions::default().k_range_n
}
pub fn ground_mu() -> f64 {
    1.0
}
pub fn wheel_mass_kg() -> f64 {
    0.5
}
pub fn pulses_per_rev() -> u32 {
    300
}
pub fn velocity_window_s() -> f64 {
    // Measured on paper-ellipse with encoders: 20 ms gave 9.6 mm last-half RMS, 50 ms 7.8 mm,
    // 100 ms 10.6 mm (count noise against lag).
    0.05
}
pub fn yes() -> bool {
    true
}
pub fn speed_mps() -> f64 {
    crate::reference::Limits::default().speed_mps
}
pub fn accel_mps2() -> f64 {
    crate::reference::Limits::default().accel_mps2
}
pub fn turn_rate_rad_s() -> f64 {
    crate::reference::Limits::default().turn_rate_rad_s
}
pub fn turn_accel_rad_s2() -> f64 {
    crate::reference::Limits::default().turn_accel_rad_s2
}
