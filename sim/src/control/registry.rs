//! Law kinds by name: what `[outer] law = "..."` refers to. The same shape as the vision
//! stage registry: every kind is a unit struct behind [`LawKind`], the built-in ones sit in a
//! `const` slice in registration order, and a [`LawRegistry`] keeps that order in a `Vec` so
//! listings and error messages are stable.

use super::law::{Law, LawContext, LawError, LawKind};
use crate::model::LawSpec;

/// The law kinds a scenario may name.
pub struct LawRegistry {
    kinds: Vec<Box<dyn LawKind>>,
}

impl std::fmt::Debug for LawRegistry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl Default for LawRegistry {
    fn default() -> Self {
        Self::builtin()
    }
}

impl LawRegistry {
    /// The built-in laws: `paper`, `look_at`, `pi`.
    pub fn builtin() -> Self {
        let mut r = Self { kinds: Vec::new() };
        for kind in super::builtin::BUILTIN {
            r.kinds.push(Box::new(*kind));
        }
        r
    }

    /// Adds a kind; a name that is taken (a built-in's included) is refused, as vision's
    /// stage registry does.
    pub fn register(&mut self, kind: impl LawKind + 'static) -> Result<&mut Self, LawError> {
        if self.kinds.iter().any(|k| k.name() == kind.name()) {
            return Err(LawError::new(
                "law",
                format!(
                    "a law kind named `{}` is registered already (known laws: {})",
                    kind.name(),
                    self.names().join(", ")
                ),
            ));
        }
        self.kinds.push(Box::new(kind));
        Ok(self)
    }

    /// Names in registration order.
    pub fn names(&self) -> Vec<&'static str> {
        self.kinds.iter().map(|k| k.name()).collect()
    }

    /// `(name, summary)` in registration order.
    pub fn list(&self) -> impl Iterator<Item = (&'static str, &'static str)> + '_ {
        self.kinds.iter().map(|k| (k.name(), k.summary()))
    }

    pub fn get(&self, name: &str) -> Option<&dyn LawKind> {
        self.kinds
            .iter()
            .find(|k| k.name() == name)
            .map(|k| k.as_ref())
    }

    /// Builds the law a spec names. An unknown kind lists the known ones.
    pub fn build(&self, spec: &LawSpec, ctx: &LawContext) -> Result<Box<dyn Law>, LawError> {
        match self.get(&spec.kind) {
            Some(kind) => kind.build(spec, ctx),
            None => Err(LawError::new(
                "law",
                format!(
                    "unknown law `{}`; known laws: {}",
                    spec.kind,
                    self.names().join(", ")
                ),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_laws_are_listed_in_order_each_with_its_setpoint_rule() {
        let r = LawRegistry::builtin();
        let names: Vec<&str> = r.list().map(|(n, _)| n).collect();
        assert_eq!(names, ["paper", "look_at", "pi", "smith"]);
        assert_eq!(format!("{r:?}"), r#"["paper", "look_at", "pi", "smith"]"#);
        // a listing line says what the law does with the error: its gain and, for the
        // integrating ones, the sum
        for (name, summary) in r.list() {
            assert!(
                summary.contains("kp * ") && !summary.contains('\n'),
                "{name}: {summary}"
            );
            assert_eq!(
                summary.contains("sum"),
                name == "pi" || name == "smith",
                "{name}"
            );
            assert_eq!(r.get(name).unwrap().summary(), summary);
        }
        assert!(r.list().any(|(_, s)| s.contains("paper's Fig. 2")));
        assert!(r.list().any(|(_, s)| s.contains("head angle at capture")));
        assert!(r.list().any(|(_, s)| s.starts_with("Smith predictor")));
    }
}
