//! criterion benchmark of a Python plugin's per-call cost, sealed in its child process (the
//! default) against in process (`flow.isolation: in_process`), on the real input sizes: a scene
//! of 2048 points and 128 query points, T = 3. The plugin (`policies/examples/toward_camera.py`)
//! does almost nothing, so the figure is the path's overhead: the arrays' trip and the call.
//!
//! `cargo bench --features bench --bench plugin` (the venv: `FLOWBENCH_VENV`, else `.venv`); `flowbench perf`
//! copies the medians into its `criterion.csv` as `plugin/sealed` and `plugin/in_process`.

use std::collections::BTreeMap;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point3;

use flowbench::flow::python::PythonModel;
use flowbench::flow::sealed::{Interpreter, SealedModel, SealedOptions};
use flowbench::flow::{FlowInput, FlowPredictor};
use flowbench::observe::Cloud;
use flowbench::spec::seed::SeedRng;

const TARGET: &str = "policies/examples/toward_camera.py";
const CLASS: &str = "TowardCamera";

fn inputs() -> (Cloud, Vec<Point3<f64>>) {
    let mut rng = SeedRng::new(7);
    let mut point = |spread: f64| {
        let mut u = || spread * (2.0 * rng.uniform() - 1.0);
        Point3::new(u(), u(), 1.0 + u())
    };
    let points: Vec<_> = (0..2048).map(|_| point(0.4)).collect();
    let query: Vec<_> = (0..128).map(|_| point(0.1)).collect();
    let cloud = Cloud { colors: vec![[0.5, 0.4, 0.3]; points.len()], labels: vec![0; points.len()], points };
    (cloud, query)
}

fn per_call(c: &mut Criterion) {
    let (cloud, query) = inputs();
    let input = FlowInput { scene: &cloud, query: &query, instruction: "open Drawer", horizon: 3, seed: 1, privileged: None, camera: None };
    let none = BTreeMap::new();
    let opts = SealedOptions { python: Interpreter::of(None), timeout_s: 30.0, load_timeout_s: 60.0, memory_mb: 8192 };
    let sealed = SealedModel::load(TARGET, CLASS, &none, "sealed".into(), opts).expect("the sealed plugin loads");
    let in_process = PythonModel::load(TARGET, CLASS, &none, "in_process".into()).expect("the in-process plugin loads");
    let mut group = c.benchmark_group("plugin");
    for (name, mut model) in [("sealed", Box::new(sealed) as Box<dyn FlowPredictor>), ("in_process", Box::new(in_process))] {
        group.bench_function(name, |b| b.iter(|| model.predict(&input).expect("a flow")));
    }
    group.finish();
}

criterion_group!(benches, per_call);
criterion_main!(benches);
