//! The exploration of the OpenAI baselines' HER (thesis section 4.2.3, ALGORITHMS.md), shared
//! by the trainers (`dexlfd_imitation::agent::Agent::explore`) and `check_env`'s hindsight
//! measure.

use rand::Rng;

/// `action + N(0, noise_eps * max)` per entry, clipped to `[-max, max]`; with probability
/// `random_eps` a uniformly random action instead.
pub fn explore(
    action: &[f64],
    noise_eps: f64,
    random_eps: f64,
    max: f64,
    rng: &mut impl Rng,
) -> Vec<f64> {
    if rng.random::<f64>() < random_eps {
        return (0..action.len())
            .map(|_| rng.random_range(-max..=max))
            .collect();
    }
    action
        .iter()
        .map(|a| {
            // Box-Muller: a standard normal draw.
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            (a + noise_eps * max * z).clamp(-max, max)
        })
        .collect()
}
