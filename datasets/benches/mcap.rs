//! MCAP write and read throughput for the Shadow-hand block-rotate episode layout: 99 env
//! steps plus the reset, each with 63 keypoints, 24 joint targets, 24 joint positions, a
//! 20-dim action, a 53-dim observation and 7-dim goals; optionally with the viewer's
//! `/viz/tf` (31 link transforms per step, of which 24 change).
//! Run with `cargo bench -p dexlfd-datasets --bench mcap`; results in BENCHMARKS.md.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dexlfd_datasets::*;

const STEPS: u32 = 99;
const EPISODES: usize = 16;

fn step(k: u32) -> StepRecord {
    let f = k as f64;
    StepRecord {
        step: k,
        sim_time: 0.04 * f,
        human_keypoints: Some(
            (0..63)
                .map(|i| ((i as f64 * 0.37 + f).sin() * 0.1) as f32)
                .collect(),
        ),
        joint_targets: (0..24).map(|i| (i as f64 + 0.1 * f).sin() as f32).collect(),
        joint_positions: (0..24).map(|i| (i as f64 + 0.1 * f).cos() as f32).collect(),
        action: if k == 0 {
            vec![]
        } else {
            (0..20).map(|i| (i as f64 * f).sin()).collect()
        },
        observation: (0..53).map(|i| (i as f64 * 0.3 + f).cos()).collect(),
        achieved_goal: vec![0.1, 0.2, 0.3, 0.5, 0.5, 0.5, 0.5],
        desired_goal: vec![0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0],
        reward: -1.0,
        ..Default::default()
    }
}

fn viz(k: u32) -> VizFrame {
    VizFrame {
        transforms: (0..31)
            .map(|l| Transform {
                parent: format!("link{}", l.max(1) - 1),
                child: format!("link{l}"),
                translation: [0.01 * l as f64, 0.0, 0.02],
                rotation_xyzw: if l < 24 {
                    [0.0, 0.0, (0.01 * k as f64).sin(), (0.01 * k as f64).cos()]
                } else {
                    [0.0, 0.0, 0.0, 1.0]
                },
            })
            .collect(),
        ..Default::default()
    }
}

fn header() -> EpisodeHeader {
    EpisodeHeader {
        task: "bench".into(),
        dt_secs: 0.04,
        t0_ns: 0,
        meta: EpisodeMeta::default(),
        urdf: None,
        env_config_json: None,
    }
}

fn write(
    path: &std::path::Path,
    steps: &[StepRecord],
    vizs: Option<&[VizFrame]>,
    durable: bool,
) -> EpisodeSummary {
    let mut w = EpisodeWriter::create(path, header()).unwrap();
    w.set_durable(durable);
    for (k, s) in steps.iter().enumerate() {
        w.write_step(s, vizs.map(|v| &v[k])).unwrap();
    }
    w.finish().unwrap()
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let steps: Vec<StepRecord> = (0..=STEPS).map(step).collect();
    let vizs: Vec<VizFrame> = (0..=STEPS).map(viz).collect();
    let mut g = c.benchmark_group("mcap");
    g.throughput(Throughput::Elements(STEPS as u64 + 1));
    let mut n = 0u64;
    for (name, with_viz) in [("steps_only", false), ("with_viz_tf", true)] {
        let path = dir.path().join(format!("{name}.mcap"));
        let s = write(&path, &steps, with_viz.then_some(vizs.as_slice()), true);
        eprintln!(
            "{name}: {} bytes per step ({} bytes per episode)",
            s.bytes / (STEPS as u64 + 1),
            s.bytes
        );
        for durable in [true, false] {
            let label = if durable { "fsync" } else { "no_fsync" };
            g.bench_function(format!("write_{name}_{label}"), |b| {
                b.iter(|| {
                    // A fresh name each time, as in a real dataset.
                    n += 1;
                    let p = dir.path().join(format!("w{n}.mcap"));
                    let s = write(&p, &steps, with_viz.then_some(vizs.as_slice()), durable);
                    std::fs::remove_file(&p).unwrap();
                    s
                })
            });
        }
        let bytes = std::fs::read(&path).unwrap();
        g.bench_function(format!("read_steps_{name}"), |b| {
            b.iter(|| episode::parse_episode(std::hint::black_box(&bytes), &path).unwrap())
        });
        g.bench_function(format!("read_arrays_{name}"), |b| {
            b.iter(|| episode::parse_episode_arrays(std::hint::black_box(&bytes), &path).unwrap())
        });
    }
    g.finish();

    // A dataset of EPISODES episodes (with /viz/tf), loaded for training on 1 and 2 threads.
    let ds_dir = dir.path().join("ds");
    let index = DatasetIndex::new(
        "bench",
        Dims {
            observation: 53,
            action: 20,
            goal: 7,
        },
        GoalDistance::RotationAngle,
        0.04,
        serde_json::Value::Null,
    );
    let mut ds = DatasetWriter::create(&ds_dir, index, None).unwrap();
    for _ in 0..EPISODES {
        let meta = EpisodeMeta::default();
        let mut w = ds.begin_episode(header()).unwrap();
        for (k, s) in steps.iter().enumerate() {
            w.write_step(s, Some(&vizs[k])).unwrap();
        }
        let s = w.finish().unwrap();
        ds.commit(&s, &meta).unwrap();
    }
    let reader = DatasetReader::open(&ds_dir).unwrap();
    let mut g = c.benchmark_group("dataset");
    g.throughput(Throughput::Elements(EPISODES as u64 * (STEPS as u64 + 1)));
    for threads in [1, 2] {
        g.bench_function(format!("load_arrays_{threads}_threads"), |b| {
            b.iter(|| reader.all_arrays(threads).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
