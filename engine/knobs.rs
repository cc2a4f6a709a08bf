//! The vocabulary of quality knobs (a leaf module: every technique declares its knobs with these
//! types next to its settings; `quality` gathers them and chooses among their values).
#![forbid(unsafe_code)]

/// One quality knob of a technique: a command-line flag and the values worth trying.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Knob {
    /// The flag without its dashes (`shadow-size` for `--shadow-size`).
    pub flag: &'static str,
    /// The values tried, in the order of their nominal cost (cheapest first).
    pub values: &'static [&'static str],
    /// The value the error is measured against (the technique's own best: at least as costly as
    /// the last of `values`).
    pub reference: &'static str,
    /// Prefixes of the names of the passes whose time the knob changes; empty: the lighting
    /// pass (present in every frame). A knob none of whose passes a frame runs is left alone.
    pub passes: &'static [&'static str],
}

impl Knob {
    /// The nominal cost rank of `value` (its index in `values`; the reference ranks last).
    pub fn rank(&self, value: &str) -> usize {
        self.values
            .iter()
            .position(|v| *v == value)
            .unwrap_or(self.values.len())
    }

    /// Whether a frame that ran the passes named `pass_names` runs one of this knob's passes.
    pub fn applies_to(&self, pass_names: &[String]) -> bool {
        self.passes.is_empty()
            || pass_names
                .iter()
                .any(|n| self.passes.iter().any(|p| n.starts_with(p)))
    }
}

/// A technique's knobs (those of one module: they mostly change its own error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Technique {
    /// Its name (`shadows`, `parallax`, ...).
    pub name: &'static str,
    /// Its knobs.
    pub knobs: &'static [Knob],
}
