//! Forward kinematics and Jacobians of the Shadow hand (24 joints, 31 links).
//! Run with `make bench` or `cargo bench -p dexlfd-retarget --bench kinematics`.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use dexlfd_robot::{shadow, Kinematics};
use nalgebra::Isometry3;

fn shadow_kinematics() -> Option<Kinematics> {
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv");
    let Some(mjcf) = shadow::mjcf_in_venv(&venv) else {
        eprintln!(
            "skipping: no Shadow hand MJCF in {} (run `make setup`)",
            venv.display()
        );
        return None;
    };
    let model = shadow::load_shadow_mjcf(&mjcf).ok()?.model;
    Some(Kinematics::new(&model))
}

fn bench(c: &mut Criterion) {
    let Some(kin) = shadow_kinematics() else {
        return;
    };
    let q: Vec<f64> = kin
        .lower()
        .iter()
        .zip(kin.upper())
        .map(|(lo, hi)| 0.5 * (lo + hi))
        .collect();
    let mut poses = vec![Isometry3::identity(); kin.link_count()];
    c.bench_function("shadow_forward_kinematics", |b| {
        b.iter(|| {
            kin.forward_into(std::hint::black_box(&q), &mut poses)
                .unwrap()
        })
    });
    let tips: Vec<usize> = shadow::FINGERTIPS
        .iter()
        .map(|t| kin.link_id(t).unwrap())
        .collect();
    kin.forward_into(&q, &mut poses).unwrap();
    c.bench_function("shadow_fingertip_jacobians_x5", |b| {
        b.iter(|| {
            for &l in &tips {
                let p = poses[l].translation.vector;
                std::hint::black_box(kin.point_jacobian(&poses, l, &p));
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
