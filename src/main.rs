use wheelbot::control::*;
use wheelbot::sim::*;
fn main() {
    let mut cfg = Config { reference: Reference::Profile(if std::env::args().nth(1).as_deref()==Some("h") {Profile::HorizontalJump} else {Profile::VerticalJump}), ..Default::default() }; if let Some(v)=std::env::args().nth(2) { cfg.params.tau_max = v.parse().unwrap(); }
    let mut s = Stepper::new(cfg).unwrap();
    loop {
        let a = s.advance(1e-3).unwrap();
        let o = s.outputs();
        if (a.time * 1000.0).round() as i64 % 100 == 0 || a.time > 5.15 { if a.time>5.15 && ((a.time*1000.0).round() as i64 % 5 != 0) {} else {
            println!("{:.4} y={:.5} x={:.4} psi_dot={:.3} phi_dot={:.3} tau={:.3} l2={:.3} ph={:?} E-W={:.12}", o.time, o.y, o.x, o.psi_dot, o.phi_dot, o.tau, o.lambda_2, o.phase, o.energy - o.motor_work);}
        }
        for e in s.new_events() { let o=e.outputs; let p=wheelbot::physics::Params::default(); let mut st=wheelbot::physics::State::zeros(); st[1]=o.theta; st[0]=o.phi; st[4]=o.phi_dot; st[5]=o.theta_dot; st[6]=o.x_dot; let f=wheelbot::physics::dynamics::flight(&p,&st,o.tau); let r=wheelbot::physics::dynamics::rolling(&p,&st,o.tau); let (_,vyc)=wheelbot::physics::dynamics::com_velocity(&p,&st); println!("EVENT {:?} at {:.12} y={} ydot={} theta={} thd={} tau={} flight_ydd={} roll_l1={} l2={} vyc={}", e.kind, o.time, o.y, o.y_dot, o.theta, o.theta_dot, o.tau, f.y_dd, r.lambda_1, r.lambda_2, vyc); }
        if a.terminated || a.time > 7.0 { break; }
    }
    println!("{:?}", s.stats());
}
#[allow(dead_code)]
fn dbg_liftoff() {}
