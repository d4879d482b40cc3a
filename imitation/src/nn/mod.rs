//! Networks: the fused MLP engine ([`fused`], with its AVX-512 products in [`kernel`]),
//! network parameters as plain vectors ([`nets`]) and binary classifiers ([`classifier`],
//! the discriminators of Goal-GAIL and PL-CGS). Uses only [`crate::core`].

pub mod classifier;
pub mod fused;
pub mod kernel;
pub mod nets;
