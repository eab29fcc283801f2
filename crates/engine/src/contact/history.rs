//! Contact history: the values a contact keeps from one step to the next. Each sub-model
//! declares its own, one [`Carry`] rule per value, and the list keeps
//! [`HISTORY_VALUES`] per contact: the normal sub-model's values first, then the
//! tangential one's. A sub-model that keeps more (a hysteretic law's largest overlap, a
//! rolling-resistance spring) declares them and, where the sum outgrows the list's room,
//! raises [`HISTORY_VALUES`].

/// Values of contact history the neighbour list keeps per contact.
pub const HISTORY_VALUES: usize = 3;

/// One contact's history, seen from the particle that owns its list entry.
pub type ContactHistory = [f64; HISTORY_VALUES];

/// How a value of contact history is carried over when a rebuild stores its pair the other
/// way round, (j, i) where it was (i, j). A pair that stays touching keeps its history
/// across a rebuild either way; one that opened has none to carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Carry {
    /// A component of a vector seen from i, such as the tangential displacement ξ: seen
    /// from j it is the negative.
    Negate,
    /// A value of the pair alike from either side, such as the largest overlap.
    Keep,
}

impl Carry {
    #[inline(always)]
    fn seen_from_other_side(self, value: f64) -> f64 {
        match self {
            Carry::Negate => -value,
            Carry::Keep => value,
        }
    }
}

/// The rule of each of a contact's history values, in the list's order; values no
/// sub-model uses stay zero, and zero is carried as zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HistoryLayout {
    pub rules: [Carry; HISTORY_VALUES],
}

impl HistoryLayout {
    /// The normal sub-model's values followed by the tangential one's (checked at compile
    /// time to fit the list's room, where the force loop is compiled for the pair of laws).
    pub(crate) const fn of(normal: &[Carry], tangential: &[Carry]) -> HistoryLayout {
        assert!(
            normal.len() + tangential.len() <= HISTORY_VALUES,
            "the sub-models keep more history than the list has room for (HISTORY_VALUES)"
        );
        let mut rules = [Carry::Keep; HISTORY_VALUES];
        let mut k = 0;
        while k < normal.len() {
            rules[k] = normal[k];
            k += 1;
        }
        while k < normal.len() + tangential.len() {
            rules[k] = tangential[k - normal.len()];
            k += 1;
        }
        HistoryLayout { rules }
    }

    /// `history` of a pair seen from its other particle.
    #[inline]
    pub fn seen_from_other_side(&self, history: ContactHistory) -> ContactHistory {
        std::array::from_fn(|k| self.rules[k].seen_from_other_side(history[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_value_is_carried_by_its_own_rule() {
        let layout = HistoryLayout::of(&[Carry::Keep], &[Carry::Negate, Carry::Negate]);
        assert_eq!(
            layout.seen_from_other_side([1.5, 2.0, -3.0]),
            [1.5, -2.0, 3.0]
        );
        let tangential_only = HistoryLayout::of(&[], &[Carry::Negate; 3]);
        assert_eq!(
            tangential_only.seen_from_other_side([1.0, -2.0, 0.0]),
            [-1.0, 2.0, -0.0]
        );
    }
}
