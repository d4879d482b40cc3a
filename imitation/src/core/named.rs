//! What the registries of parts share (methods, goal samplers, curricula: each file submits
//! its entry): listing them in order and finding one by name.

/// A registered part's entry.
pub trait Named: Sync + 'static {
    fn name(&self) -> &'static str;
    /// Where it is listed among the others (lower first), then by name.
    fn order(&self) -> u32;
    /// Other names that select it.
    fn aliases(&self) -> &'static [&'static str] {
        &[]
    }
}

/// The entries in listing order.
pub fn sorted<T: Named>(entries: impl IntoIterator<Item = &'static T>) -> Vec<&'static T> {
    let mut all: Vec<&'static T> = entries.into_iter().collect();
    all.sort_by_key(|e| (e.order(), e.name()));
    all
}

/// The entry named `name` (or with it as an alias); the error names the `kind` and lists the
/// names there are.
pub fn find<T: Named>(all: &[&'static T], name: &str, kind: &str) -> Result<&'static T, String> {
    all.iter()
        .copied()
        .find(|e| e.name() == name || e.aliases().contains(&name))
        .ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|e| e.name()).collect();
            format!("unknown {kind} '{name}' (one of {})", names.join(", "))
        })
}
