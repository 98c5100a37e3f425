//! criterion benchmarks of the pure-Rust parts of a policy step: observation downsampling
//! (back-projection, 1 cm voxels, FPS to 2048), weighted Kabsch, plan_from_flow, and flow
//! validation, on inputs the size of the real ones (a 640×360 frame, 128 query points, T = 3).
//!
//! `cargo bench --features bench --bench pure -- --save-baseline <name>` keeps a named baseline; the `csv_output`
//! feature writes `target/criterion/<group>/<bench>/new/raw.csv` with criterion's stable columns.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use flowbench::flow::{validate_flow, Flow};
use flowbench::observe::cloud::{backproject, BackprojectOptions};
use flowbench::observe::downsample::{farthest_point_sample, voxel_downsample};
use flowbench::observe::Intrinsics;
use flowbench::policy::config::PolicyConfig;
use flowbench::policy::kabsch::weighted_kabsch;
use flowbench::policy::plan_from_flow;
use flowbench::spec::seed::SeedRng;

const W: usize = 640;
const H: usize = 360;

/// A table seen from 48° above with a box on it: depth and labels like a real frame's.
fn frame() -> (Vec<f32>, Vec<i32>, Intrinsics) {
    let k = Intrinsics::from_fovy(W, H, 56.2);
    let mut depth = vec![0f32; W * H];
    let mut seg = vec![-1; W * H];
    for r in 0..H {
        for c in 0..W {
            let i = r * W + c;
            let table = 0.9 + 0.8 * (H - r) as f64 / H as f64;
            let in_box = (250..390).contains(&c) && (150..260).contains(&r);
            depth[i] = if in_box { (table - 0.15) as f32 } else { table as f32 };
            seg[i] = if in_box {
                7
            } else if r % 97 == 0 {
                2
            } else {
                1
            };
        }
    }
    (depth, seg, k)
}

fn motion() -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(0.01, -0.005, 0.02), UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.1, 0.02)))
}

/// 128 query points around a TCP and their flow under a rigid motion over T = 3.
fn flow_case() -> (Vec<Point3<f64>>, Flow, Point3<f64>) {
    let mut rng = SeedRng::new(7);
    let tcp = Point3::new(0.05, 0.1, 0.8);
    let query: Vec<Point3<f64>> =
        (0..128).map(|_| tcp + Vector3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * 0.1).collect();
    let m = motion();
    let tracks = query
        .iter()
        .map(|q| {
            let mut p = *q;
            let mut t = vec![p];
            for _ in 0..3 {
                p = m * p;
                t.push(p);
            }
            t
        })
        .collect();
    (query, Flow { tracks }, tcp)
}

fn observe(c: &mut Criterion) {
    let (depth, seg, k) = frame();
    let opts = BackprojectOptions { min_depth: 0.1, max_depth: 3.0, stride: 1 };
    let robot: Vec<bool> = seg.iter().map(|&l| l == 2).collect();
    let mut g = c.benchmark_group("observe");
    g.bench_function("backproject_640x360", |b| b.iter(|| backproject(&depth, &seg, None, Some(&robot), &k, &opts).unwrap()));
    let raw = backproject(&depth, &seg, None, Some(&robot), &k, &opts).unwrap();
    g.bench_function("voxel_1cm", |b| b.iter(|| voxel_downsample(&raw, 0.01)));
    let voxels = voxel_downsample(&raw, 0.01);
    g.bench_function("fps_2048", |b| {
        b.iter_batched(|| SeedRng::new(3), |mut rng| farthest_point_sample(&voxels, 2048, &mut rng), BatchSize::SmallInput)
    });
    g.finish();
}

fn policy(c: &mut Criterion) {
    let (query, flow, tcp) = flow_case();
    let weights: Vec<f64> = query.iter().map(|q| 1.0 / ((q - tcp).norm() + 0.1)).collect();
    let moved = flow.step(1);
    let cfg = PolicyConfig::default();
    let mut g = c.benchmark_group("policy");
    g.bench_function("weighted_kabsch_128", |b| b.iter(|| weighted_kabsch(&query, &moved, &weights).unwrap()));
    g.bench_function("plan_from_flow_128x4", |b| b.iter(|| plan_from_flow(&flow, &tcp, &cfg).unwrap()));
    g.bench_function("validate_flow_128x4", |b| b.iter(|| validate_flow(&flow, &query, 3).unwrap()));
    g.finish();
}

criterion_group!(benches, observe, policy);
criterion_main!(benches);
