//! The methods a run can name. Each method's file registers itself with
//! `inventory::submit!` ([`MethodEntry`]): its name and aliases, whether it needs demos, the
//! settings tables it reads and how it is built from them. Nothing else lists the methods, so
//! a method written in its own file (in this crate or in a crate that uses it: `tests/parts.rs`
//! registers one) is trained by name, resumed from checkpoints and compared like the built-in
//! ones.

use std::collections::BTreeMap;

use dexlfd_sim::EnvSpec;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::Method;

/// The settings tables of a run that its parts own (`[goal_gail]`, `[ddpgfd]`, ...), each
/// read by the part that owns it as its own type, with its defaults where a table or a
/// field is not given.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Tables(pub BTreeMap<String, toml::Value>);

impl Tables {
    /// The table `name` as `T` (its defaults where the table or a field is missing).
    pub fn get<T: DeserializeOwned + Default>(&self, name: &str) -> Result<T, String> {
        match self.0.get(name) {
            None => Ok(T::default()),
            Some(v) => v.clone().try_into().map_err(|e| format!("[{name}]: {e}")),
        }
    }

    /// Sets the table `name` to `value`.
    pub fn set<T: Serialize>(&mut self, name: &str, value: &T) -> Result<(), String> {
        let v = toml::Value::try_from(value).map_err(|e| format!("[{name}]: {e}"))?;
        self.0.insert(name.into(), v);
        Ok(())
    }

    /// Changes the table `name` through its type (tests and small budgets).
    pub fn update<T: DeserializeOwned + Default + Serialize>(
        &mut self,
        name: &str,
        change: impl FnOnce(&mut T),
    ) -> Result<(), String> {
        let mut v: T = self.get(name)?;
        change(&mut v);
        self.set(name, &v)
    }
}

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

/// Every registered method, in listing order.
pub fn methods() -> Vec<&'static MethodEntry> {
    let mut all: Vec<_> = inventory::iter::<MethodEntry>.into_iter().collect();
    all.sort_by_key(|m| (m.order, m.name));
    all
}

/// The method named `name` (or one of its aliases).
pub fn method(name: &str) -> Result<&'static MethodEntry, String> {
    let all = methods();
    all.iter()
        .copied()
        .find(|m| m.name == name || m.aliases.contains(&name))
        .ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|m| m.name).collect();
            format!("unknown method '{name}' ({})", names.join(", "))
        })
}

/// Whether some registered method reads the table `name`.
pub fn owns_table(name: &str) -> bool {
    methods().iter().any(|m| m.tables.contains(&name))
}
