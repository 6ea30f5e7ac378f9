//! The right-hand side must not allocate: a counting global allocator around
//! `std::alloc::System` counts the allocations of this thread across 1000
//! `ArmModel::accel_into` calls for every reduction (after a warm-up call).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use flexarm_core::plant::fem::basis::Reduction;
use flexarm_core::plant::reduced::ArmModel;
use flexarm_core::plant::params::{ArmParams, Damping};
use flexarm_core::plant::PlantModel;

struct Counting;

thread_local! {
    // Per thread, so that the test harness's own threads do not interfere.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: the thread-local may already be gone during thread teardown.
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        System.alloc_zeroed(layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        System.realloc(ptr, layout, new_size)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

fn check(params: ArmParams, reduction: Reduction) {
    let model = ArmModel::new(params, reduction).unwrap();
    let n = model.ndof();
    let q: Vec<f64> = (0..n).map(|i| if i < 2 { 0.4 - 0.9 * i as f64 } else { 1e-3 * (i as f64).sin() }).collect();
    let mut qd: Vec<f64> = (0..n).map(|i| if i < 2 { 0.7 } else { 1e-2 * (i as f64).cos() }).collect();
    let mut d = model.data();
    model.accel_into(&mut d, &q, &qd, [0.1, -0.2]).unwrap(); // warm-up
    let before = allocations();
    let mut sum = 0.0;
    for k in 0..1000 {
        qd[0] = 0.7 + 1e-4 * k as f64;
        model.accel_into(&mut d, &q, &qd, [0.1, -0.2]).unwrap();
        sum += d.rhs[0];
    }
    let count = allocations() - before;
    assert!(sum.is_finite());
    assert_eq!(count, 0, "{reduction}: {count} allocations in 1000 accel_into calls");
}

#[test]
fn accel_into_does_not_allocate() {
    // Sanity check of the counter itself.
    let before = allocations();
    let v = std::hint::black_box(vec![1.0f64; 16]);
    assert!(allocations() > before);
    drop(v);

    let reductions = [Reduction::Paper, Reduction::Modal(3, 3), Reduction::CraigBampton(3, 3), Reduction::Full];
    for r in reductions {
        check(ArmParams::default(), r);
        check(ArmParams { geometric_stiffening: true, ..ArmParams::default() }, r);
        check(ArmParams { damping: Damping::Rayleigh { alpha: 0.1, beta: 1e-4 }, joint2_mass: 0.1, payload_inertia: 1e-4, ..ArmParams::default() }, r);
    }
}

/// The exact plant's closed-loop pieces: the measurement map onto a small-deflection
/// controller model and q̈ with the input gain M⁻¹B.
#[test]
fn exact_plant_loop_pieces_do_not_allocate() {
    use flexarm_core::plant::LoopPlant;
    use flexarm_core::plant::exact::ExactArmModel;
    let ex = ExactArmModel::new(ArmParams { elements: [2, 3], ..ArmParams::default() }, 3, 5).unwrap();
    let ctrl = ArmModel::new(ArmParams::default(), Reduction::Paper).unwrap();
    let n = ex.ndof();
    let q: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64).sin()).collect();
    let mut qd: Vec<f64> = (0..n).map(|i| 0.5 * (i as f64).cos()).collect();
    let (mut map, mut d) = (ex.measurement_map(&ctrl).unwrap(), ex.data());
    let (mut qc, mut qcd) = (vec![0.0; ctrl.ndof()], vec![0.0; ctrl.ndof()]);
    ex.measure(&mut map, &q, &qd, &mut qc, &mut qcd);
    ex.accel_and_input_gain(&mut d, &q, &qd, [0.1, -0.2], None, true).unwrap(); // warm-up
    let before = allocations();
    let mut sum = 0.0;
    for k in 0..1000 {
        qd[0] = 0.7 + 1e-4 * k as f64;
        ex.measure(&mut map, &q, &qd, &mut qc, &mut qcd);
        ex.accel_and_input_gain(&mut d, &q, &qd, [0.1, -0.2], None, true).unwrap();
        sum += d.rhs[0] + qc[2];
    }
    let count = allocations() - before;
    assert!(sum.is_finite());
    assert_eq!(count, 0, "{count} allocations in 1000 measure + accel_and_input_gain calls");
}
