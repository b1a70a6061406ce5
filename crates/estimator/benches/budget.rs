//! The paper's budget (§1, §5): estimation and search within 400 ms per
//! period. Criterion measures every part; a summary table at the end prints
//! each as a fraction of the budget (median of 15 batches, `Instant`).
//!
//! `cargo bench -p antislip-estimator` (add `-- 'rls|closed'` to run a subset).

use std::hint::black_box;
use std::time::{Duration, Instant};

use antislip_estimator::{
    AdhesionCurve, BracketConfig, Brent, ClosedForm, ClosedFormConfig, DeConfig,
    DifferentialEvolution, DoubleExponential, EstimatorConfig, Float, GoldenSection,
    OnlineEstimator, OptimumSearch, Preset, Rls, RlsConfig, RlsVariant, Sample, SearcherConfig,
    SearcherKind,
};
use criterion::Criterion;

const BUDGET: f64 = 0.4; // s

/// Samples of the wet-moving curve along a slip sweep (the stream an RLS
/// sees), cycled by the benches.
fn samples<T: Float>() -> Vec<Sample<T>> {
    let curve = Preset::WetMoving.curve::<f64>();
    (0..64)
        .map(|k| {
            let p = f64::from(k % 16) / 16.0;
            let v = 0.1 + 3.4 * if p < 0.5 { 2.0 * p } else { 2.0 - 2.0 * p };
            Sample::new(T::from_f64(v), T::from_f64(curve.mu(v)))
        })
        .collect()
}

/// A curve that drifts as an RLS estimate does: a random walk of ±1 % per
/// period in c1, a and b around wet-moving (deterministic).
fn drifting<T: Float>() -> Vec<DoubleExponential<T>> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 0.02 - 0.01
    };
    let mut beta = Preset::WetMoving.params().to_array();
    (0..256)
        .map(|_| {
            beta[0] *= 1.0 + uniform();
            beta[1] = beta[0];
            beta[2] *= 1.0 + uniform();
            beta[3] *= 1.0 + uniform();
            DoubleExponential::from_array(beta.map(T::from_f64)).expect("valid")
        })
        .collect()
}

fn rls<T: Float>(variant: RlsVariant) -> Rls<T> {
    Rls::new(RlsConfig::of_variant(variant)).expect("valid")
}

/// The bare cost of the paper DE's μ evaluations: 15 000 of them.
fn mu_15000<T: Float>(curve: &DoubleExponential<T>, xs: &[T; 50]) -> T {
    let mut acc = T::ZERO;
    for _ in 0..300 {
        for &x in xs {
            acc += curve.mu(black_box(x));
        }
    }
    acc
}

fn xs<T: Float>() -> [T; 50] {
    core::array::from_fn(|i| T::from_f64(0.01 + 9.99 * (i as f64 + 0.5) / 50.0))
}

/// Every benchmark as a named closure, for criterion and the summary.
type Job = (String, Box<dyn FnMut()>);

fn jobs() -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    macro_rules! precision {
        ($t:ty, $name:literal) => {{
            for (label, variant) in [
                ("full", RlsVariant::Full),
                ("linear", RlsVariant::Linear),
                ("bank", RlsVariant::Bank),
            ] {
                let mut r = rls::<$t>(variant);
                let data = samples::<$t>();
                let mut k = 0;
                jobs.push((
                    format!("rls_update/{label}/{}", $name),
                    Box::new(move || {
                        k = (k + 1) % data.len();
                        let _ = black_box(r.update(black_box(data[k])));
                    }),
                ));
            }
            let dry = Preset::Dry.curve::<$t>();
            let xs = xs::<$t>();
            jobs.push((
                format!("mu_15000/{}", $name),
                Box::new(move || {
                    black_box(mu_15000(&dry, &xs));
                }),
            ));
            // The scalar reference first, then the search (8 trials in
            // lanes), so that the summary can print their ratio.
            let mut de = DifferentialEvolution::<$t>::new(DeConfig::paper()).expect("valid");
            jobs.push((
                format!("de_paper_scalar/{}", $name),
                Box::new(move || {
                    black_box(de.search_scalar(black_box(&dry)));
                }),
            ));
            let mut de = DifferentialEvolution::<$t>::new(DeConfig::paper()).expect("valid");
            jobs.push((
                format!("de_paper/{}", $name),
                Box::new(move || {
                    black_box(de.search(black_box(&dry)));
                }),
            ));
            for scalar in [true, false] {
                let mut fast = DifferentialEvolution::<$t>::new(DeConfig::fast()).expect("valid");
                let curves = drifting::<$t>();
                let mut k = 0;
                jobs.push((
                    format!(
                        "de_fast_drifting{}/{}",
                        if scalar { "_scalar" } else { "" },
                        $name
                    ),
                    Box::new(move || {
                        k = (k + 1) % curves.len();
                        let curve = black_box(&curves[k]);
                        black_box(if scalar {
                            fast.search_scalar(curve)
                        } else {
                            fast.search(curve)
                        });
                    }),
                ));
            }
            let mut golden = GoldenSection::<$t>::new(BracketConfig::default()).expect("valid");
            jobs.push((
                format!("golden/{}", $name),
                Box::new(move || {
                    black_box(golden.search(black_box(&dry)));
                }),
            ));
            let mut brent = Brent::<$t>::new(BracketConfig::default()).expect("valid");
            jobs.push((
                format!("brent/{}", $name),
                Box::new(move || {
                    black_box(brent.search(black_box(&dry)));
                }),
            ));
            let mut closed = ClosedForm::<$t>::new(ClosedFormConfig::default()).expect("valid");
            jobs.push((
                format!("closed_form/{}", $name),
                Box::new(move || {
                    black_box(closed.search(black_box(&dry)));
                }),
            ));
            for (label, kind) in [
                ("de_paper", None),
                (
                    "de_fast",
                    Some(SearcherConfig::DifferentialEvolution(DeConfig::fast())),
                ),
                (
                    "golden",
                    Some(SearcherConfig::of_kind(SearcherKind::GoldenSection)),
                ),
                ("brent", Some(SearcherConfig::of_kind(SearcherKind::Brent))),
                (
                    "closed_form",
                    Some(SearcherConfig::of_kind(SearcherKind::ClosedForm)),
                ),
            ] {
                let config = EstimatorConfig {
                    searcher: kind.unwrap_or_default(),
                    ..EstimatorConfig::<$t>::default()
                };
                let mut estimator = OnlineEstimator::new(config).expect("valid");
                let data = samples::<$t>();
                let mut k = 0;
                jobs.push((
                    format!("period/bank+{label}/{}", $name),
                    Box::new(move || {
                        k = (k + 1) % data.len();
                        let _ = black_box(estimator.update(black_box(data[k])));
                    }),
                ));
            }
            let config = EstimatorConfig {
                rls: RlsConfig::of_variant(RlsVariant::Full),
                searcher: SearcherConfig::of_kind(SearcherKind::ClosedForm),
                ..EstimatorConfig::<$t>::default()
            };
            let mut estimator = OnlineEstimator::new(config).expect("valid");
            let data = samples::<$t>();
            let mut k = 0;
            jobs.push((
                format!("period/full+closed_form/{}", $name),
                Box::new(move || {
                    k = (k + 1) % data.len();
                    let _ = black_box(estimator.update(black_box(data[k])));
                }),
            ));
        }};
    }
    precision!(f64, "f64");
    precision!(f32, "f32");
    jobs
}

/// Median time per call over 15 batches of about 20 ms each.
fn time(job: &mut dyn FnMut()) -> Duration {
    let start = Instant::now();
    let mut calls = 0_u32;
    while start.elapsed() < Duration::from_millis(20) {
        job();
        calls += 1;
    }
    let mut batches: Vec<f64> = (0..15)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                job();
            }
            t.elapsed().as_secs_f64() / f64::from(calls)
        })
        .collect();
    batches.sort_by(f64::total_cmp);
    Duration::from_secs_f64(batches[batches.len() / 2])
}

fn main() {
    // `--calls K NAME`: only run the job NAME K times (for instruction
    // counts: `valgrind --tool=callgrind` with K and 2K calls, subtracted).
    // `--side-by-side [FILTER]`: only the table of each `*_scalar` job
    // against its search (no criterion run).
    let argv: Vec<String> = std::env::args().collect();
    if let Some(p) = argv.iter().position(|a| a == "--calls") {
        let calls: u32 = argv[p + 1].parse().expect("--calls K NAME");
        let name = &argv[p + 2];
        let mut jobs = jobs();
        let (_, job) = jobs
            .iter_mut()
            .find(|(n, _)| n == name)
            .expect("no job of that name");
        for _ in 0..calls {
            job();
        }
        return;
    }
    check_same_bits();
    if let Some(p) = argv.iter().position(|a| a == "--side-by-side") {
        let filter: Vec<String> = argv[p + 1..].to_vec();
        let selected =
            |name: &str| filter.is_empty() || filter.iter().any(|f| name.contains(f.as_str()));
        compare_paths(&mut jobs(), &selected);
        return;
    }
    let mut criterion = Criterion::default().configure_from_args();
    // The positional arguments are name filters, as criterion's.
    let mut filter: Vec<String> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a.starts_with("--") {
            let takes_value = [
                "--warm-up-time",
                "--measurement-time",
                "--sample-size",
                "--save-baseline",
                "--baseline",
                "--noise-threshold",
                "--significance-level",
                "--confidence-level",
                "--nresamples",
                "--profile-time",
                "--output-format",
                "--color",
                "--plotting-backend",
            ];
            if takes_value.contains(&a.as_str()) {
                args.next();
            }
        } else if !a.starts_with('-') {
            // Criterion takes one regex; alternatives `a|b` are honoured here.
            filter.extend(a.split('|').map(str::to_owned));
        }
    }
    let selected =
        |name: &str| filter.is_empty() || filter.iter().any(|f| name.contains(f.as_str()));
    let mut jobs = jobs();
    for (name, job) in &mut jobs {
        if selected(name) {
            criterion.bench_function(name, |b| b.iter(&mut *job));
        }
    }
    criterion.final_summary();
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }
    println!("\n{:<34} {:>12} {:>14}", "benchmark", "time", "of 400 ms");
    let mut bare = [0.0_f64; 2];
    for (name, job) in &mut jobs {
        if !selected(name) {
            continue;
        }
        let t = time(job.as_mut()).as_secs_f64();
        if name.starts_with("mu_15000") {
            bare[usize::from(name.ends_with("f32"))] = t;
        }
        let precision = usize::from(name.ends_with("f32"));
        let mut ratio = String::new();
        if name.starts_with("de_paper") && bare[precision] > 0.0 {
            ratio = format!("  ({:.2}× the bare μ cost)", t / bare[precision]);
        }
        println!(
            "{name:<34} {:>9.1} ns {:>13.2e}{ratio}",
            t * 1e9,
            t / BUDGET
        );
    }
    compare_paths(&mut jobs, &selected);
}

/// Each `*_scalar` job against its lane search, batches alternating.
fn compare_paths(jobs: &mut [Job], selected: &dyn Fn(&str) -> bool) {
    println!(
        "\n{:<34} {:>12} {:>12} {:>8}",
        "scalar path vs search", "scalar", "search", "ratio"
    );
    let names: Vec<String> = jobs.iter().map(|(n, _)| n.clone()).collect();
    for (ia, name) in names.iter().enumerate() {
        let Some(partner) = name.split_once("_scalar/").map(|(k, p)| format!("{k}/{p}")) else {
            continue;
        };
        let Some(ib) = names.iter().position(|n| *n == partner) else {
            continue;
        };
        if !selected(name) || !selected(&partner) {
            continue;
        }
        let (a, b) = if ia < ib {
            let (l, r) = jobs.split_at_mut(ib);
            (&mut l[ia].1, &mut r[0].1)
        } else {
            let (l, r) = jobs.split_at_mut(ia);
            (&mut r[0].1, &mut l[ib].1)
        };
        let (ta, tb) = side_by_side(a.as_mut(), b.as_mut());
        println!(
            "{partner:<34} {:>9.1} µs {:>9.1} µs {:>7.2}×",
            ta * 1e6,
            tb * 1e6,
            ta / tb
        );
    }
}

/// The fastest batch of each of two jobs over 40 batches each, the batches
/// alternating so that both see the same load on a shared machine.
fn side_by_side(a: &mut dyn FnMut(), b: &mut dyn FnMut()) -> (f64, f64) {
    let start = Instant::now();
    let mut calls = 0_u32;
    while start.elapsed() < Duration::from_millis(5) {
        a();
        calls += 1;
    }
    let batch = |job: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..calls {
            job();
        }
        t.elapsed().as_secs_f64() / f64::from(calls)
    };
    let mut best = [f64::INFINITY; 2];
    for _ in 0..40 {
        best[0] = best[0].min(batch(&mut *a));
        best[1] = best[1].min(batch(&mut *b));
    }
    (best[0], best[1])
}

/// The lane search and the scalar reference give the same bits in this
/// optimised build (the tests check it too, in the test profile): every
/// preset, 4 seeds, 3 searches in a row, the paper's and the fast settings,
/// f64 and f32.
fn check_same_bits() {
    fn same<T: Float>(config: DeConfig<T>, curve: &DoubleExponential<T>) {
        let mut a = DifferentialEvolution::new(config).expect("valid");
        let mut b = a.clone();
        for _ in 0..3 {
            let (x, y) = (a.search(curve), b.search_scalar(curve));
            let bits = |r: &antislip_estimator::SearchResult<T>| {
                [r.slip_velocity, r.mu, r.spread].map(|v| v.to_f64().to_bits())
            };
            assert_eq!(bits(&x), bits(&y));
            assert_eq!((x.evaluations, x.iterations), (y.evaluations, y.iterations));
            assert!(a == b, "population or generator state differs");
        }
    }
    for preset in Preset::ALL {
        for seed in 0..4 {
            same::<f64>(
                DeConfig {
                    seed,
                    ..DeConfig::paper()
                },
                &preset.curve(),
            );
            same::<f32>(
                DeConfig {
                    seed,
                    ..DeConfig::paper()
                },
                &preset.curve(),
            );
            same::<f64>(
                DeConfig {
                    seed,
                    ..DeConfig::fast()
                },
                &preset.curve(),
            );
            same::<f32>(
                DeConfig {
                    seed,
                    ..DeConfig::fast()
                },
                &preset.curve(),
            );
        }
    }
}
