//! The paper's scenario A end to end in the library, without logging:
//! 6 s of simulated braking (60,000 RK4 steps, 6,000 control updates,
//! 375 estimator periods), with the paper's DE and with the closed form.

use std::hint::black_box;

use antislip_sim::{NullRecorder, Override, Scenario, run};
use criterion::{Criterion, criterion_group, criterion_main};

fn scenario(searcher: &str) -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper-straight.toml"
    );
    let overrides = vec![
        Override::from_key_value("estimator.searcher.kind", searcher, String::new())
            .unwrap_or_else(|e| panic!("{e}")),
    ];
    Scenario::from_file_with_overrides(path, &overrides).unwrap_or_else(|e| panic!("{e}"))
}

fn paper_scenario(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper-straight end to end");
    group.sample_size(20);
    for searcher in ["de", "closed-form"] {
        let s = scenario(searcher);
        group.bench_function(searcher, |b| {
            b.iter(|| run(black_box(&s), &mut NullRecorder))
        });
    }
    group.finish();
}

criterion_group!(benches, paper_scenario);
criterion_main!(benches);
