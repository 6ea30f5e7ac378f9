use flexarm_core::exact::ExactArmModel;
use flexarm_core::params::ArmParams;
fn main() {
    for (n, p) in [(1, 2), (1, 3), (1, 4), (1, 6), (2, 2), (2, 3), (2, 4), (3, 3), (4, 2), (10, 2)] {
        let m = ExactArmModel::new(ArmParams { elements: [n, n], ..Default::default() }, p, p + 4).unwrap();
        let w = m.linear_frequencies(false).unwrap();
        println!("n={n} p={p}: {:.4?} .. max {:.3e}", &w[..4.min(w.len())], w.last().unwrap());
    }
}
