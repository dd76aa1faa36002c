//! The image terms (DESIGN.md §6) and [`PerTerm`], a value per term indexed by [`Term`].
//!
//! **Order bookkeeping** (DESIGN.md §2): order n = number of scattering events in the medium on the path; surfaces
//! do not count. Every contribution falls into one term: surfaces lit directly (no medium scattering), order 1, 2,
//! 3+ (paths without surface bounces), and `indirect` (paths that mix surface bounces with medium scattering or
//! bounce twice). Their sum is the full image.

use std::ops::{Index, IndexMut};

/// The image terms, in output order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Term {
    Surface,
    Order1,
    Order2,
    Order3Plus,
    Indirect,
}

/// Every term, in output order.
pub const TERMS: [Term; 5] = [
    Term::Surface,
    Term::Order1,
    Term::Order2,
    Term::Order3Plus,
    Term::Indirect,
];

impl Term {
    /// The name used in file names, sidecars and reports.
    pub fn name(self) -> &'static str {
        match self {
            Term::Surface => "surface",
            Term::Order1 => "order1",
            Term::Order2 => "order2",
            Term::Order3Plus => "order3plus",
            Term::Indirect => "indirect",
        }
    }

    /// The term a medium scattering event contributes to: after `scatterings` events (this one included), with or
    /// without a surface bounce earlier on the path.
    pub fn of_scattering(scatterings: u32, had_surface: bool) -> Term {
        if had_surface {
            return Term::Indirect;
        }
        match scatterings {
            0 => Term::Surface,
            1 => Term::Order1,
            2 => Term::Order2,
            _ => Term::Order3Plus,
        }
    }
}

/// One value per term.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PerTerm<T>(pub [T; 5]);

impl<T> PerTerm<T> {
    pub fn from_fn(mut f: impl FnMut(Term) -> T) -> Self {
        Self(TERMS.map(&mut f))
    }

    /// (term, value) pairs in output order.
    pub fn iter(&self) -> impl Iterator<Item = (Term, &T)> {
        TERMS.into_iter().zip(self.0.iter())
    }

    pub fn values(&self) -> impl Iterator<Item = &T> {
        self.0.iter()
    }
}

impl<T> Index<Term> for PerTerm<T> {
    type Output = T;
    fn index(&self, t: Term) -> &T {
        &self.0[t as usize]
    }
}

impl<T> IndexMut<Term> for PerTerm<T> {
    fn index_mut(&mut self, t: Term) -> &mut T {
        &mut self.0[t as usize]
    }
}
