
use super::*;
use crate::blocks::controller::Controller;

#[test]
fn gains_round_trip_and_errors_name_the_gain() {
    let c = NonAdaptive::default();
    let t = c.with_gains(&[("kd", 12.5)]).unwrap();
    let g = t.gains();
    assert_eq!((g[0].value, g[1].value, g[2].value), (800.0, 12.5, 1.0));
    assert!(c.with_gains(&[("kd", -1.0)]).unwrap_err().to_string().contains("`kd`"));
    assert!(c.with_gains(&[("kp", 0.0)]).unwrap_err().to_string().contains("(0, inf]"));
    let e = c.with_gains(&[("kc1", 1.0)]).unwrap_err().to_string();
    assert!(e.contains("`params`") && e.contains("kp, kd, ka"), "{e}");
    let e = ZeroTorque.with_gains(&[("kp", 1.0)]).unwrap_err().to_string();
    assert!(e.contains("no gains"), "{e}");
    let a = Adaptive::default().with_gains(&[("kc1", 50.0), ("kc2", 10.0)]).unwrap();
    assert_eq!(a.gains().iter().map(|g| g.value).collect::<Vec<_>>(), vec![50.0, 10.0, 1.0]);
    assert_eq!(JointPd::default().with_gains(&[]).unwrap().name(), "pd");
}
