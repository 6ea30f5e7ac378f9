use super::*;

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2).map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2)).sum()
}

fn bits(r: &BbbcResult) -> Vec<u64> {
    let mut v: Vec<u64> = r.best_x.iter().map(|x| x.to_bits()).collect();
    v.push(r.best_f.to_bits());
    for h in &r.history {
        v.push(h.best_f.to_bits());
        v.push(h.iteration_best_f.to_bits());
        v.push(h.spread.to_bits());
        v.push(h.evaluations as u64);
        v.extend(h.best_x.iter().map(|x| x.to_bits()));
        v.extend(h.centre.iter().map(|x| x.to_bits()));
    }
    v
}

// Stated accuracy. The Big Bang's spread shrinks only like 1/k, so after 300
// iterations of 40 candidates the sphere error is ~1e-7 in 2-d and ~1e-4 in 5-d
// (medians over seeds 0..10); the bounds below are about 10x those.
#[test]
fn sphere_converges_in_2_and_5_d() {
    for (d, tol) in [(2usize, 1e-5), (5, 1e-3)] {
        for seed in [7, 8, 9] {
            let opts = BbbcOptions { population: 40, max_iterations: 300, seed, ..Default::default() };
            let r = minimize(sphere, &vec![-5.0; d], &vec![3.0; d], &opts).unwrap();
            assert!(r.best_f < tol, "d = {d}: best_f = {}", r.best_f);
            assert!(r.best_x.iter().all(|x| x.abs() < tol.sqrt()), "d = {d}: {:?}", r.best_x);
            assert_eq!(r.evaluations, 40 * 300);
            assert_eq!(r.stop_reason, StopReason::MaxIterations);
        }
    }
}

#[test]
fn sphere_best_crunch_converges() {
    let opts = BbbcOptions { crunch: Crunch::Best, population: 40, max_iterations: 300, ..Default::default() };
    let r = minimize(sphere, &[-5.0; 3], &[3.0; 3], &opts).unwrap();
    assert!(r.best_f < 1e-4, "best_f = {}", r.best_f);
}

#[test]
fn shifted_sphere_converges_off_centre() {
    // Optimum near the box corner: the centre of mass must still get there.
    let c = [4.2, -4.5, 3.9];
    let f = |x: &[f64]| x.iter().zip(&c).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    let opts = BbbcOptions { population: 40, max_iterations: 300, seed: 3, ..Default::default() };
    let r = minimize(f, &[-5.0; 3], &[5.0; 3], &opts).unwrap();
    assert!(r.best_f < 1e-4, "best_f = {}", r.best_f);
}

#[test]
fn rosenbrock_converges_in_2_d() {
    let opts = BbbcOptions { population: 50, max_iterations: 1000, seed: 1, ..Default::default() };
    let r = minimize(rosenbrock, &[-2.0; 2], &[2.0; 2], &opts).unwrap();
    assert!(r.best_f < 1e-6, "best_f = {}", r.best_f);
    assert!((r.best_x[0] - 1.0).abs() < 2e-2 && (r.best_x[1] - 1.0).abs() < 4e-2, "{:?}", r.best_x);
}

#[test]
fn rosenbrock_improves_in_4_d() {
    let opts = BbbcOptions { population: 50, max_iterations: 2000, seed: 2, ..Default::default() };
    let r = minimize(rosenbrock, &[-2.0; 4], &[2.0; 4], &opts).unwrap();
    assert!(r.best_f < 1e-2, "best_f = {}", r.best_f);
}

#[test]
fn bit_identical_across_thread_counts() {
    let f = |x: &[f64]| rosenbrock(x) + (3.0 * x[0]).sin();
    let opts = BbbcOptions { population: 37, max_iterations: 60, seed: 12345, ..Default::default() };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| minimize(f, &[-2.0; 4], &[2.0; 4], &opts).unwrap())
    };
    let r1 = run(1);
    let b1 = bits(&r1);
    assert_eq!(r1.history.len(), 60);
    for t in [2, 4] {
        assert_eq!(b1, bits(&run(t)), "{t} threads differ from 1 thread");
    }
    // The batch variant (serial evaluator) gives the same bits too.
    let rb = minimize_batch(|b: &[Vec<f64>]| b.iter().map(|x| f(x)).collect(), &[-2.0; 4], &[2.0; 4], &opts)
        .unwrap();
    assert_eq!(b1, bits(&rb));
    // A different seed gives a different run.
    let other = BbbcOptions { seed: 12346, ..opts.clone() };
    assert_ne!(b1, bits(&minimize(f, &[-2.0; 4], &[2.0; 4], &other).unwrap()));
}

#[test]
fn non_finite_costs_are_penalised_and_counted() {
    // NaN on x0 > 1, +inf on x0 < -1, finite sphere elsewhere.
    let f = |x: &[f64]| {
        if x[0] > 1.0 {
            f64::NAN
        } else if x[0] < -1.0 {
            f64::INFINITY
        } else {
            sphere(x)
        }
    };
    let opts = BbbcOptions { population: 30, max_iterations: 100, ..Default::default() };
    let lo = [-4.0, -4.0];
    let hi = [4.0, 4.0];
    let r = minimize(f, &lo, &hi, &opts).unwrap();
    // Count independently: re-run the batch variant and count non-finite outputs.
    let mut count = 0usize;
    let rb = minimize_batch(
        |b: &[Vec<f64>]| {
            let v: Vec<f64> = b.iter().map(|x| f(x)).collect();
            count += v.iter().filter(|c| !c.is_finite()).count();
            v
        },
        &lo,
        &hi,
        &opts,
    )
    .unwrap();
    assert_eq!(r, rb);
    assert_eq!(r.failed_evaluations, count);
    assert!(count > 0 && count < r.evaluations);
    assert!(r.best_f < 1e-4 && r.best_f.is_finite(), "best_f = {}", r.best_f);
    assert!(r.history.iter().all(|h| h.centre.iter().all(|c| c.is_finite())));
}

#[test]
fn panics_and_all_failed_evaluations_do_not_abort() {
    let opts = BbbcOptions { population: 10, max_iterations: 5, penalty: 1e12, ..Default::default() };
    // The panic hook prints the panic messages; the run goes on.
    let r = minimize(|x: &[f64]| if x[0] > 0.0 { panic!("boom") } else { f64::NAN }, &[-1.0], &[1.0], &opts)
        .unwrap();
    assert_eq!(r.evaluations, 50);
    assert_eq!(r.failed_evaluations, 50);
    assert_eq!(r.best_f, 1e12);
    assert_eq!(r.iterations, 5);
}

#[test]
fn evaluation_budget_is_exact() {
    for budget in [1usize, 7, 40, 123, 1000] {
        let mut calls = 0usize;
        let opts = BbbcOptions { population: 20, max_iterations: 1000, max_evaluations: Some(budget), ..Default::default() };
        let r = minimize_batch(
            |b: &[Vec<f64>]| {
                calls += b.len();
                b.iter().map(|x| sphere(x)).collect()
            },
            &[-1.0; 3],
            &[1.0; 3],
            &opts,
        )
        .unwrap();
        assert_eq!(calls, budget);
        assert_eq!(r.evaluations, budget);
        assert_eq!(r.history.last().unwrap().evaluations, budget);
        assert_eq!(r.iterations, budget.div_ceil(20));
        assert_eq!(r.stop_reason, StopReason::MaxEvaluations);
    }
}

#[test]
fn tolerance_and_callback_stop() {
    let opts = BbbcOptions { population: 20, max_iterations: 10_000, tol: Some(1e-3), ..Default::default() };
    let r = minimize(sphere, &[-1.0; 2], &[1.0; 2], &opts).unwrap();
    assert_eq!(r.stop_reason, StopReason::Tolerance);
    let last = r.history.last().unwrap();
    assert!(last.spread < 1e-3);
    assert!(r.history[..r.history.len() - 1].iter().all(|h| h.spread >= 1e-3));
    assert!(r.iterations < 10_000);

    let mut seen = Vec::new();
    let opts = BbbcOptions { population: 5, max_iterations: 100, ..Default::default() };
    let r = minimize_with(
        sphere,
        &[-1.0; 2],
        &[1.0; 2],
        &opts,
        |rec| {
            seen.push(rec.iteration);
            if rec.iteration == 4 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )
    .unwrap();
    assert_eq!(seen, vec![1, 2, 3, 4]);
    assert_eq!(r.stop_reason, StopReason::Callback);
    assert_eq!(r.evaluations, 20);
}

#[test]
fn history_is_consistent() {
    let opts = BbbcOptions { population: 15, max_iterations: 30, ..Default::default() };
    let r = minimize(sphere, &[-2.0; 3], &[1.0; 3], &opts).unwrap();
    for (i, h) in r.history.iter().enumerate() {
        assert_eq!(h.iteration, i + 1);
        assert_eq!(h.evaluations, 15 * (i + 1));
        assert_eq!(h.best_f, sphere(&h.best_x));
        assert!(h.iteration_best_f >= h.best_f);
        assert!(h.centre.iter().all(|c| (-2.0..=1.0).contains(c)));
        if i > 0 {
            assert!(h.best_f <= r.history[i - 1].best_f);
        }
    }
    assert_eq!(r.history.last().unwrap().best_x, r.best_x);
}

#[test]
fn elitism_off_best_crunch_follows_current_iteration() {
    let f = |x: &[f64]| sphere(x);
    let opts = BbbcOptions { population: 8, max_iterations: 20, crunch: Crunch::Best, elitism: false, ..Default::default() };
    let r = minimize(f, &[-1.0; 2], &[1.0; 2], &opts).unwrap();
    for h in &r.history {
        assert_eq!(f(&h.centre), h.iteration_best_f);
    }
    let opts = BbbcOptions { elitism: true, ..opts };
    let r = minimize(f, &[-1.0; 2], &[1.0; 2], &opts).unwrap();
    for h in &r.history {
        assert_eq!(h.centre, h.best_x);
    }
}

#[test]
fn bad_options_name_the_field() {
    let ok = BbbcOptions::default();
    let msg = |o: &BbbcOptions, lo: &[f64], hi: &[f64]| minimize(sphere, lo, hi, o).unwrap_err().to_string();
    let cases: Vec<(BbbcOptions, Vec<f64>, Vec<f64>, &str)> = vec![
        (BbbcOptions { population: 0, ..ok.clone() }, vec![0.0], vec![1.0], "`population`"),
        (BbbcOptions { population: MAX_POPULATION + 1, ..ok.clone() }, vec![0.0], vec![1.0], "`population`"),
        (BbbcOptions { population: MAX_POPULATION, ..ok.clone() }, vec![0.0; 51], vec![1.0; 51], "`population`"),
        (BbbcOptions { alpha: 0.0, ..ok.clone() }, vec![0.0], vec![1.0], "`alpha`"),
        (BbbcOptions { alpha: -1.0, ..ok.clone() }, vec![0.0], vec![1.0], "`alpha`"),
        (BbbcOptions { alpha: f64::NAN, ..ok.clone() }, vec![0.0], vec![1.0], "`alpha`"),
        (BbbcOptions { max_iterations: 0, ..ok.clone() }, vec![0.0], vec![1.0], "`max_iterations`"),
        (BbbcOptions { max_evaluations: Some(0), ..ok.clone() }, vec![0.0], vec![1.0], "`max_evaluations`"),
        (BbbcOptions { tol: Some(-1.0), ..ok.clone() }, vec![0.0], vec![1.0], "`tol`"),
        (BbbcOptions { penalty: f64::INFINITY, ..ok.clone() }, vec![0.0], vec![1.0], "`penalty`"),
        (BbbcOptions { shift_epsilon: 0.0, ..ok.clone() }, vec![0.0], vec![1.0], "`shift_epsilon`"),
        (ok.clone(), vec![0.0, 1.0], vec![1.0, 1.0], "`lower[1]`"),
        (ok.clone(), vec![2.0], vec![1.0], "`lower[0]`"),
        (ok.clone(), vec![0.0, 0.0], vec![1.0], "`upper`"),
        (ok.clone(), vec![], vec![], "`lower`"),
        (ok.clone(), vec![f64::NEG_INFINITY], vec![1.0], "`lower[0]`"),
        (ok.clone(), vec![0.0], vec![f64::NAN], "`upper[0]`"),
        (ok.clone(), vec![-f64::MAX], vec![f64::MAX], "`upper[0]`"),
    ];
    for (o, lo, hi, field) in cases {
        let m = msg(&o, &lo, &hi);
        assert!(m.contains(field), "expected {field} in {m:?}");
    }
    // Error before any evaluation.
    let mut called = false;
    let e = minimize_batch(
        |b: &[Vec<f64>]| {
            called = true;
            vec![0.0; b.len()]
        },
        &[0.0],
        &[0.0],
        &ok,
    );
    assert!(e.is_err() && !called);
}

#[test]
fn ask_tell_by_hand_equals_minimize_and_x0_is_the_first_candidate() {
    let f = |x: &[f64]| rosenbrock(x) + (3.0 * x[0]).sin();
    let opts = BbbcOptions { population: 9, max_iterations: 25, seed: 5, ..Default::default() };
    let mut st = Bbbc::new(&[-2.0; 3], &[2.0; 3], &opts).unwrap();
    let mut asked = 0;
    while st.stop_reason().is_none() {
        let costs: Vec<f64> = st.ask().iter().map(|x| f(x)).collect();
        asked += costs.len();
        // Asking again without telling gives the same candidates.
        let again: Vec<f64> = st.ask().iter().map(|x| f(x)).collect();
        assert_eq!(costs, again);
        st.tell(&costs).unwrap();
    }
    assert!(st.ask().is_empty());
    assert!(st.tell(&[]).is_err());
    let r = st.into_result();
    assert_eq!(asked, 9 * 25);
    assert_eq!(bits(&r), bits(&minimize(f, &[-2.0; 3], &[2.0; 3], &opts).unwrap()));

    let x0 = vec![1.0, 1.0, 1.0];
    let mut st = Bbbc::new(&[-2.0; 3], &[2.0; 3], &BbbcOptions { x0: Some(x0.clone()), ..opts.clone() }).unwrap();
    assert_eq!(st.ask()[0], x0);
    let e = Bbbc::new(&[-2.0; 3], &[2.0; 3], &BbbcOptions { x0: Some(vec![3.0, 0.0, 0.0]), ..opts }).unwrap_err();
    assert!(e.to_string().contains("`x0[0]`"), "{e}");
}

#[test]
fn wrong_batch_length_is_an_error() {
    let e = minimize_batch(|_b: &[Vec<f64>]| vec![1.0], &[0.0], &[1.0], &BbbcOptions::default()).unwrap_err();
    assert!(e.to_string().contains("batch evaluator output"), "{e}");
}
