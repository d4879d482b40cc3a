//! The methods a run can name. Each method's file registers itself with
//! `inventory::submit!` ([`MethodEntry`]): its name and aliases, whether it needs demos, the
//! settings tables it reads and how it is built from them. Nothing else lists the methods, so
//! a method written in its own file (in this crate or in a crate that uses it: `tests/parts.rs`
//! registers one) is trained by name, resumed from checkpoints and compared like the built-in
//! ones.

use super::Method;
use crate::core::named::{find, sorted, Named};
use crate::core::tables::Tables;
use dexlfd_sim::EnvSpec;

/// What a method is built from: the run's tables, the task and the run seed.
pub struct MethodSettings<'a> {
    pub tables: &'a Tables,
    pub spec: &'a EnvSpec,
    pub seed: u64,
}

/// One method a run can name (`method = "..."`, `--method`).
pub struct MethodEntry {
    pub name: &'static str,
    /// Other names that select it (`gail` for `goal-gail`).
    pub aliases: &'static [&'static str],
    pub needs_demos: bool,
    /// The tables it reads, its own first (Goal-SGAIL also reads `goal_gail`).
    pub tables: &'static [&'static str],
    /// Where it is listed among the others (lower first), then by name.
    pub order: u32,
    /// The method with the run's settings, before any data; an error says which setting
    /// cannot run.
    pub build: fn(&MethodSettings<'_>) -> Result<Box<dyn Method>, String>,
    /// Writes every field of its tables into `tables`, the defaults where none was given (a
    /// run's `config.toml` records every setting in force): `tables.update::<T>(name, |_| {})`
    /// for each table it reads.
    pub complete: fn(&mut Tables) -> Result<(), String>,
}

inventory::collect!(MethodEntry);

impl Named for MethodEntry {
    fn name(&self) -> &'static str {
        self.name
    }
    fn order(&self) -> u32 {
        self.order
    }
    fn aliases(&self) -> &'static [&'static str] {
        self.aliases
    }
}

/// Every registered method, in listing order.
pub fn methods() -> Vec<&'static MethodEntry> {
    sorted(inventory::iter::<MethodEntry>)
}

/// The method named `name` (or one of its aliases).
pub fn method(name: &str) -> Result<&'static MethodEntry, String> {
    find(&methods(), name, "method")
}
