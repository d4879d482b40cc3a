//! Which t-test gives back the thesis's p-values? Tables 4.1-4.3 (Kuang 2023) list, per task
//! and stage, each seed's stage improvement (rounded to 0.01) and "the p-value of a one-sample
//! t-test". The seeds test (`compare::one_sample_t_test` on the per-seed values) is run on
//! every published cell; the cells where it gives the published value back (within the
//! rounding of the inputs: 0.005, or below 0.0005 where the thesis prints 0) are listed.
//! The pooled test (on each epoch x seed improvement) needs the per-epoch values the tables do
//! not give; where the seeds test misses, the published p is mostly the smaller one, which is
//! what pooling 10 epochs per seed does.

use dexlfd_imitation::experiment::stats::one_sample_t_test;

/// (table and task, per-seed rows of 4 stages, published p per stage).
#[rustfmt::skip]
#[allow(clippy::type_complexity)]
fn tables() -> Vec<(&'static str, Vec<[f64; 4]>, [f64; 4])> {
    vec![
        ("4.1 FetchPush", vec![[0.03, 0.44, 0.11, 0.0], [0.03, 0.52, 0.04, -0.02], [0.0, 0.38, 0.11, 0.01], [0.05, 0.46, 0.09, 0.01], [0.04, 0.41, 0.04, -0.01]], [0.022, 0.0, 0.001, 0.335]),
        ("4.1 FetchSlide", vec![[0.0, 0.0, 0.04, 0.05], [0.0, 0.01, 0.01, 0.03], [0.0, 0.03, 0.07, 0.0], [0.0, -0.01, 0.10, 0.06], [0.0, 0.01, -0.03, 0.03]], [0.378, 0.172, 0.005, 0.009]),
        ("4.1 FetchPickAndPlace", vec![[0.10, 0.03, -0.01, 0.01], [0.06, 0.06, -0.04, -0.03], [0.10, 0.04, 0.0, -0.02], [0.11, 0.06, 0.0, 0.01], [0.12, 0.15, 0.09, 0.03]], [0.0, 0.0, 0.269, 1.0]),
        ("4.1 HandManipulateEggRotate", vec![[0.11, 0.13, -0.01, -0.01], [0.09, 0.08, -0.03, -0.02], [0.11, 0.14, -0.01, -0.03], [0.10, 0.08, -0.01, -0.01], [0.15, 0.09, -0.02, 0.02]], [0.0, 0.0, 0.012, 0.211]),
        ("4.1 HandManipulateBlockRotateXYZ", vec![[0.06, 0.25, 0.05, -0.12], [0.05, 0.20, 0.14, -0.03], [0.06, 0.23, 0.09, -0.06], [0.04, 0.17, 0.10, 0.0], [0.07, 0.24, 0.06, -0.13]], [0.0, 0.0, 0.0, 0.0]),
        ("4.1 HandManipulatePenRotate", vec![[0.04, 0.11, 0.06, 0.06], [0.08, 0.07, 0.03, -0.02], [0.05, 0.13, 0.03, 0.08], [0.04, 0.11, 0.08, 0.03], [0.05, 0.09, 0.03, 0.03]], [0.0, 0.0, 0.0, 0.001]),
        ("4.2 FetchPush", vec![[0.01, 0.11, 0.01, 0.01], [-0.01, 0.08, 0.0, -0.02], [-0.01, -0.03, 0.0, 0.0], [-0.01, 0.06, 0.0, 0.0], [-0.01, 0.0, 0.0, 0.0]], [0.177, 0.006, 0.302, 0.273]),
        ("4.2 FetchSlide", vec![[-0.01, 0.01, 0.01, -0.02], [0.0, 0.0, -0.02, -0.04], [0.0, -0.02, -0.01, 0.0], [0.0, -0.01, 0.05, 0.06], [0.0, -0.01, -0.01, 0.10]], [0.646, 0.301, 0.817, 0.186]),
        ("4.2 FetchPickAndPlace", vec![[0.02, -0.02, 0.0, 0.0], [0.0, -0.05, -0.01, 0.0], [-0.03, -0.08, -0.03, -0.01], [-0.02, 0.03, 0.03, 0.02], [-0.01, 0.10, 0.11, 0.04]], [0.127, 0.686, 0.025, 0.028]),
        ("4.2 HandManipulateEggRotate", vec![[0.02, 0.01, 0.0, 0.02], [-0.01, -0.03, -0.03, -0.01], [-0.01, 0.01, -0.01, 0.01], [0.0, -0.03, 0.02, 0.01], [0.0, 0.05, 0.02, 0.03]], [0.974, 0.768, 0.901, 0.046]),
        ("4.2 HandManipulateBlockRotateXYZ", vec![[0.01, 0.0, 0.02, 0.04], [-0.02, -0.02, 0.09, 0.15], [-0.02, 0.04, 0.07, 0.11], [0.0, 0.0, 0.07, 0.15], [0.0, -0.02, 0.03, 0.0]], [0.291, 0.938, 0.0, 0.0]),
        ("4.2 HandManipulatePenRotate", vec![[0.01, 0.01, 0.01, 0.03], [0.03, 0.0, 0.0, -0.02], [0.01, 0.0, -0.01, 0.01], [0.0, -0.01, 0.02, 0.0], [0.0, 0.01, -0.02, 0.01]], [0.096, 0.695, 0.953, 0.282]),
        ("4.3 Goal-SGAIL - HER (teleop)", vec![[0.0, 0.06, 0.07, -0.05], [0.02, 0.07, 0.05, -0.01], [0.02, 0.13, 0.07, -0.03]], [0.083, 0.0, 0.001, 0.0]),
        ("4.3 Goal-SGAIL - Goal-GAIL (teleop)", vec![[0.02, 0.08, 0.14, 0.06], [0.03, 0.09, 0.22, 0.15], [0.05, 0.17, 0.22, 0.17]], [0.0, 0.0, 0.0, 0.0]),
    ]
}

#[test]
fn the_seeds_t_test_gives_back_12_of_the_56_published_p_values() {
    let mut reproduced = Vec::new();
    let (mut smaller, mut larger) = (0, 0);
    for (name, rows, published) in tables() {
        let mut line = format!("{name:36}");
        for s in 0..4 {
            let x: Vec<f64> = rows.iter().map(|r| r[s]).collect();
            let p = one_sample_t_test(&x);
            let hit = p.is_some_and(|p| {
                (p - published[s]).abs() < 0.0051 || (published[s] == 0.0 && p < 0.0005)
            });
            line += &format!(
                " {:>6}/{:<5}{}",
                p.map(|p| format!("{p:.3}")).unwrap_or("-".into()),
                published[s],
                if hit { "*" } else { " " }
            );
            if hit {
                reproduced.push(format!("{name} stage {}", s + 1));
            } else if p.is_some_and(|p| published[s] < p) {
                smaller += 1;
            } else {
                larger += 1;
            }
        }
        eprintln!("{line}");
    }
    eprintln!(
        "seeds test reproduces {} of 56; of the others the published p is smaller in {smaller}, \
         larger (or the test undefined) in {larger}",
        reproduced.len()
    );
    assert_eq!(reproduced.len(), 12, "{reproduced:#?}");
    assert!(smaller > 3 * larger, "{smaller} vs {larger}");
}
