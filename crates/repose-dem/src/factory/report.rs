//! What a factory has done: counts, times and how far insertion fell behind its schedule.

use std::fmt;

/// A factory's account of its insertions, for the run summary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FactoryReport {
    /// Particles the factory is to insert in all.
    pub requested: usize,
    /// Particles inserted so far.
    pub inserted: usize,
    /// Particles due by the last step but not inserted yet (waiting for room).
    pub pending: usize,
    /// Particles inserted at a later step than the first one at which they were due.
    pub late: usize,
    /// Largest delay between a particle's due time and its insertion [s].
    pub max_delay: f64,
    /// Insertion rate, for a factory that inserts at a rate [1/s].
    pub rate: Option<f64>,
    /// Time of the first insertion [s].
    pub first_insertion: Option<f64>,
    /// Time of the last insertion [s].
    pub last_insertion: Option<f64>,
    /// Time of the last late insertion [s].
    pub last_late_insertion: Option<f64>,
}

impl FactoryReport {
    /// Whether every requested particle is in the world.
    pub fn is_complete(&self) -> bool {
        self.inserted >= self.requested
    }

    /// Whether insertion fell behind its schedule: some particles came late or are still waiting.
    pub fn fell_behind(&self) -> bool {
        self.late > 0 || self.pending > 0
    }

    /// A sentence on the lateness, if any: "insertion fell behind the rate of 2000 /s:
    /// 312 particles were inserted late (by up to 0.0143 s), the last at t = 0.5120 s".
    pub fn lateness(&self) -> Option<String> {
        if !self.fell_behind() {
            return None;
        }
        let schedule = match self.rate {
            Some(r) => format!("the rate of {r} /s"),
            None => "schedule".to_string(),
        };
        let mut text = format!("insertion fell behind {schedule}");
        let mut sep = ":";
        if self.late > 0 {
            text += &format!(
                "{sep} {} particle{} inserted late (by up to {} s)",
                self.late,
                if self.late == 1 { " was" } else { "s were" },
                seconds(self.max_delay)
            );
            if let Some(t) = self.last_late_insertion {
                text += &format!(", the last at t = {} s", seconds(t));
            }
            sep = ";";
        }
        if self.pending > 0 {
            text += &format!(
                "{sep} {} particle{} still waiting for room in the region",
                self.pending,
                if self.pending == 1 { " is" } else { "s are" }
            );
        }
        Some(text)
    }
}

impl fmt::Display for FactoryReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "inserted {} of {} particles",
            self.inserted, self.requested
        )?;
        if let (Some(a), Some(b)) = (self.first_insertion, self.last_insertion) {
            if a == b {
                write!(f, " at t = {} s", seconds(a))?;
            } else {
                write!(f, " from t = {} s to {} s", seconds(a), seconds(b))?;
            }
        }
        if let Some(text) = self.lateness() {
            write!(f, "; {text}")?;
        }
        Ok(())
    }
}

/// A time for people: four decimals from a millisecond up, three significant digits below [s].
fn seconds(t: f64) -> String {
    if t == 0.0 || t.abs() >= 1e-3 {
        format!("{t:.4}")
    } else {
        format!("{t:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_time_reports_say_nothing_of_lateness() {
        let r = FactoryReport {
            requested: 10,
            inserted: 10,
            rate: Some(100.0),
            first_insertion: Some(0.0),
            last_insertion: Some(0.09),
            ..Default::default()
        };
        assert!(r.is_complete() && !r.fell_behind());
        assert_eq!(r.lateness(), None);
        assert_eq!(
            r.to_string(),
            "inserted 10 of 10 particles from t = 0.0000 s to 0.0900 s"
        );
    }

    #[test]
    fn late_reports_say_how_many_and_when() {
        let r = FactoryReport {
            requested: 2000,
            inserted: 1990,
            pending: 10,
            late: 312,
            max_delay: 0.0143,
            rate: Some(2000.0),
            first_insertion: Some(0.0),
            last_insertion: Some(1.2),
            last_late_insertion: Some(1.2),
        };
        let text = r.to_string();
        assert!(
            text.contains(
                "insertion fell behind the rate of 2000 /s: 312 particles were inserted late \
                 (by up to 0.0143 s), the last at t = 1.2000 s; 10 particles are still waiting"
            ),
            "{text}"
        );
        let one = FactoryReport {
            requested: 5,
            inserted: 5,
            late: 1,
            max_delay: 2e-5,
            last_late_insertion: Some(4e-4),
            ..Default::default()
        };
        assert_eq!(
            one.lateness().unwrap(),
            "insertion fell behind schedule: 1 particle was inserted late (by up to 2.000e-5 s), \
             the last at t = 4.000e-4 s"
        );
    }
}
