//! Series that stay within a memory bound however long a run is: every sample is kept until the
//! series holds `max`, then every other one is dropped and from then on every second sample is
//! taken, and so on (the kept samples stay evenly spaced). Trails and plots use it; telemetry.csv
//! keeps every row.

/// Decides which samples of a stream a bounded series keeps.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Keep {
    max: usize,
    every: u64,
    seen: u64,
}

impl Keep {
    /// A series of at most `max` samples (at least 2).
    pub fn new(max: usize) -> Self {
        Self {
            max: max.max(2),
            every: 1,
            seen: 0,
        }
    }

    /// Every how many samples of the stream one is kept now.
    pub fn every(&self) -> u64 {
        self.every
    }

    /// Whether the next sample of the stream is kept.
    pub fn take(&mut self) -> bool {
        let keep = self.seen.is_multiple_of(self.every);
        self.seen += 1;
        keep
    }

    /// After a push that left the series `len` long: whether to halve it now (with [`halve`]);
    /// from then on half as many samples are taken.
    pub fn full(&mut self, len: usize) -> bool {
        if len >= self.max {
            self.every *= 2;
            true
        } else {
            false
        }
    }
}

/// Keeps the samples at even positions.
pub fn halve<T>(v: &mut Vec<T>) {
    let mut i = 0usize;
    v.retain(|_| {
        let keep = i.is_multiple_of(2);
        i += 1;
        keep
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bounded_series_keeps_evenly_spaced_samples_under_its_bound() {
        let mut keep = Keep::new(1000);
        let mut v: Vec<u64> = Vec::new();
        for i in 0..1_000_000u64 {
            if keep.take() {
                v.push(i);
                if keep.full(v.len()) {
                    halve(&mut v);
                }
            }
        }
        assert!(v.len() <= 1000 && v.len() >= 400, "{}", v.len());
        let step = v[1] - v[0];
        assert!(v.windows(2).all(|w| w[1] - w[0] == step));
    }
}
