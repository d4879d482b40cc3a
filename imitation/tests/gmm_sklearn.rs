//! The Rust variational Bayesian mixture (`src/samplers/gmm.rs`) gives scikit-learn's log-likelihoods on the
//! same data: scikit-learn 1.7.2's `BayesianGaussianMixture(weight_concentration_prior_type=
//! "dirichlet_distribution")` with its defaults, run in `.venv`, on fixed synthetic data (the
//! shapes GDP and PL-CGS fit: goal pairs of 4 and 6 dimensions, three clusters).
//!
//! Two checks. On overlapping clusters (EM takes 10-20 iterations) the Rust fit starts from
//! scikit-learn's own k-means labels (`KMeans(n_clusters=3, n_init=1, random_state=0)`, the
//! initialisation the mixture runs), so that the two EM paths can be compared step for step:
//! every point's log-likelihood within 1e-6 and the same number of iterations. On
//! well-separated clusters the Rust fit uses its own k-means, which then finds the same
//! partition, with the same tolerance.

use std::path::PathBuf;
use std::process::Command;

use dexlfd_imitation::samplers::gmm::{BayesGmm, GmmConfig};
use rand::{Rng, SeedableRng};

fn python() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python")
}

/// Three Gaussian-ish clusters (sums of uniforms) of different sizes in `dim`, `spread`
/// times wider than the default.
fn data(dim: usize, seed: u64, spread: f64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::new();
    for (c, (n, w)) in [(300usize, 0.3f64), (200, 0.6), (100, 0.2)]
        .iter()
        .enumerate()
    {
        let spread = spread * w;
        for _ in 0..*n {
            for j in 0..dim {
                let centre = if (j + c) % 3 == 0 {
                    4.0 * c as f64
                } else {
                    -2.0 * c as f64
                };
                let u: f64 = (0..3).map(|_| rng.random::<f64>() - 0.5).sum();
                x.push(centre + spread * u);
            }
        }
    }
    x
}

/// scikit-learn's (score_samples, n_iter_, k-means labels) on `x`, scored at `x` itself.
fn sklearn(x: &[f64], dim: usize) -> (Vec<f64>, usize, Vec<usize>) {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("x.txt");
    let text: Vec<String> = x
        .chunks(dim)
        .map(|r| {
            r.iter()
                .map(|v| format!("{v:.17e}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    std::fs::write(&path, text.join("\n")).unwrap();
    let script = format!(
        "import numpy as np\n\
         from sklearn.mixture import BayesianGaussianMixture\n\
         from sklearn.cluster import KMeans\n\
         x = np.loadtxt(r'{}', ndmin=2)\n\
         m = BayesianGaussianMixture(n_components=3, weight_concentration_prior_type='dirichlet_distribution', random_state=0).fit(x)\n\
         print(m.n_iter_)\n\
         print(' '.join(repr(float(v)) for v in m.score_samples(x)))\n\
         print(' '.join(str(int(v)) for v in KMeans(n_clusters=3, n_init=1, random_state=0).fit(x).labels_))\n",
        path.display()
    );
    let o = Command::new(python())
        .args(["-c", &script])
        .output()
        .expect(".venv's python runs (make setup)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    let mut lines = out.lines();
    let iters = lines.next().unwrap().trim().parse().unwrap();
    let mut numbers = || -> Vec<String> {
        lines
            .next()
            .unwrap()
            .split_whitespace()
            .map(String::from)
            .collect()
    };
    let scores = numbers().iter().map(|v| v.parse().unwrap()).collect();
    let labels = numbers().iter().map(|v| v.parse().unwrap()).collect();
    (scores, iters, labels)
}

fn compare(dim: usize, ours: &BayesGmm, x: &[f64], theirs: &[f64], iters: usize) {
    let mine = ours.score_samples(x);
    assert_eq!(mine.len(), theirs.len());
    let worst = mine
        .iter()
        .zip(theirs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "dim {dim}: {} points, iterations {} (scikit-learn {iters}), largest difference {worst:.2e}",
        mine.len(),
        ours.iterations
    );
    assert!(worst < 1e-6, "dim {dim}: largest difference {worst}");
    assert_eq!(ours.iterations, iters, "dim {dim}: iterations");
}

#[test]
fn log_likelihoods_equal_scikit_learns_from_its_initialisation() {
    for (dim, seed) in [(4usize, 1u64), (6, 2)] {
        let x = data(dim, seed, 13.0);
        let (theirs, iters, labels) = sklearn(&x, dim);
        let mut resp = vec![0.0; labels.len() * 3];
        for (i, &l) in labels.iter().enumerate() {
            resp[i * 3 + l] = 1.0;
        }
        let m = BayesGmm::fit_from_responsibilities(&x, dim, &GmmConfig::default(), &resp).unwrap();
        assert!(
            m.iterations >= 10,
            "dim {dim}: EM should take a while here ({})",
            m.iterations
        );
        compare(dim, &m, &x, &theirs, iters);
    }
}

#[test]
fn log_likelihoods_equal_scikit_learns_with_our_own_k_means() {
    for (dim, seed) in [(4usize, 1u64), (6, 2)] {
        let x = data(dim, seed, 1.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let m = BayesGmm::fit(&x, dim, &GmmConfig::default(), &mut rng).unwrap();
        let (theirs, iters, _) = sklearn(&x, dim);
        compare(dim, &m, &x, &theirs, iters);
    }
}
