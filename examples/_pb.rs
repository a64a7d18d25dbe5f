use std::time::Instant;
use omnibot::plant::*; use omnibot::robot::*; use omnibot::control::*; use omnibot::reference::*;
fn main(){
  let fr = Friction::Coulomb{wheel_n:5.0, transverse_n:5.0, smoothing_mps:0.005};
  let mut pl = AnalyticPlant::new([(RobotParams::PAPER, fr, RobotState{pose: Vec3::zeros(), twist: Vec3::new(0.05,0.02,0.1)})]);
  pl.set_voltages(0,[3.0,-2.0,1.0]);
  let n=2_000_000; let t=Instant::now();
  for _ in 0..n { pl.step(1e-3).unwrap(); }
  println!("plant step {:.1} ns {:?}", t.elapsed().as_nanos() as f64/n as f64, pl.state(0).pose);
  let mut c = Backstepping::adaptive(RobotParams::PAPER, Gains::default(), SignMode::Tanh(0.01), Saturation::Scale, Estimates{m_hat_kg:35.0,j_hat_kg_m2:10.0,k_hat_n:0.0}, AdaptOptions::default());
  let r = Reference::Ellipse{center_m: nalgebra::Vector2::zeros(), radii_m: nalgebra::Vector2::new(0.2,0.3), omega_rad_s:0.3, phase_rad:0.0, heading: Heading::Fixed(1.57)};
  let t=Instant::now(); let mut acc=0.0;
  for i in 0..n { let tt = i as f64*1e-3; let inp = ControlInput{t_s:tt, dt_s:1e-3, pose: Vec3::new(0.2,0.01*(tt.sin()),1.5), twist: Vec3::new(0.0,0.09,0.0), reference: r.sample(tt)}; acc += c.update(&inp).applied_v[0]; }
  let t2=Instant::now(); let mut acc2=0.0;
  for i in 0..n { let tt = i as f64*1e-3; acc2 += r.sample(tt).z[0]; }
  println!("ref {:.1} ns {acc2}", t2.elapsed().as_nanos() as f64/n as f64);
  let smp = r.sample(1.0);
  let t3=Instant::now(); let mut acc3=0.0;
  for i in 0..n { let tt = i as f64*1e-3; let inp = ControlInput{t_s:tt, dt_s:1e-3, pose: Vec3::new(0.2,0.01*(tt*0.0),1.5+tt*1e-9), twist: Vec3::new(0.0,0.09,0.0), reference: smp}; acc3 += c.update(&inp).applied_v[0]; }
  println!("ctrl {:.1} ns {acc3}", t3.elapsed().as_nanos() as f64/n as f64);
  println!("ref+ctrl {:.1} ns {acc}", t.elapsed().as_nanos() as f64/n as f64);
}
#[allow(dead_code)]
fn x(){}
