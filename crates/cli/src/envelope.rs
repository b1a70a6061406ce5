//! A signal kept for drawing in memory that does not grow with its length:
//! per time bucket its smallest, largest and mean value. The buckets start
//! one sample period wide and double (pairs merged) whenever there would
//! be more than `2 * columns` of them, so a signal of any length is held
//! in between `columns` and `2 * columns` buckets, each at least as fine
//! as a display pixel column of a figure `columns` pixels wide.

/// One time bucket of a signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bucket {
    /// Time of its first sample \[s\].
    pub t_first: f64,
    /// Time of its last sample \[s\].
    pub t_last: f64,
    /// Its smallest value (in the signal's unit).
    pub min: f64,
    /// Its largest value.
    pub max: f64,
    /// The sum of its values.
    pub sum: f64,
    /// Its number of samples (0: empty).
    pub n: u64,
}

impl Bucket {
    const EMPTY: Self = Self {
        t_first: f64::NAN,
        t_last: f64::NAN,
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        sum: 0.0,
        n: 0,
    };

    /// The mean of its values (NaN when empty).
    pub fn mean(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.sum / self.n as f64
        }
    }

    /// The middle of its samples' times \[s\].
    pub fn t_mid(&self) -> f64 {
        0.5 * (self.t_first + self.t_last)
    }

    fn add(&mut self, t: f64, y: f64) {
        if self.n == 0 {
            self.t_first = t;
        }
        self.t_last = t;
        self.min = self.min.min(y);
        self.max = self.max.max(y);
        self.sum += y;
        self.n += 1;
    }

    fn merge(a: &Self, b: &Self) -> Self {
        match (a.n, b.n) {
            (0, _) => *b,
            (_, 0) => *a,
            _ => Self {
                t_first: a.t_first,
                t_last: b.t_last,
                min: a.min.min(b.min),
                max: a.max.max(b.max),
                sum: a.sum + b.sum,
                n: a.n + b.n,
            },
        }
    }
}

/// A signal decimated into at most `2 * columns` time buckets.
#[derive(Debug, Clone)]
pub struct Envelope {
    /// Time of the first sample \[s\] (the buckets' origin).
    origin: Option<f64>,
    /// Width of a bucket \[s\] (0 until the second distinct sample time).
    width: f64,
    columns: usize,
    buckets: Vec<Bucket>,
}

impl Envelope {
    /// An empty signal for a figure `columns` pixels wide (at least 1).
    pub fn new(columns: usize) -> Self {
        Self {
            origin: None,
            width: 0.0,
            columns: columns.max(1),
            buckets: Vec::with_capacity(2 * columns.max(1) + 1),
        }
    }

    /// Adds the sample `y` at `t` \[s\]; times must not decrease. A
    /// non-finite `y` or `t` is left out.
    pub fn push(&mut self, t: f64, y: f64) {
        if !(t.is_finite() && y.is_finite()) {
            return;
        }
        let origin = *self.origin.get_or_insert(t);
        if self.width == 0.0 {
            if t > origin {
                // The first bucket width: the first sample interval.
                self.width = t - origin;
            } else {
                self.bucket(0).add(t, y);
                return;
            }
        }
        let mut index = ((t - origin) / self.width).floor().max(0.0) as usize;
        while index >= 2 * self.columns {
            self.halve();
            index = ((t - origin) / self.width).floor().max(0.0) as usize;
        }
        self.bucket(index).add(t, y);
    }

    fn bucket(&mut self, index: usize) -> &mut Bucket {
        if self.buckets.len() <= index {
            self.buckets.resize(index + 1, Bucket::EMPTY);
        }
        &mut self.buckets[index]
    }

    /// Doubles the bucket width: merges the buckets pairwise.
    fn halve(&mut self) {
        let merged: Vec<Bucket> = self
            .buckets
            .chunks(2)
            .map(|p| match p {
                [a, b] => Bucket::merge(a, b),
                [a] => *a,
                _ => Bucket::EMPTY,
            })
            .collect();
        self.buckets.clear();
        self.buckets.extend(merged);
        self.width *= 2.0;
    }

    /// The non-empty buckets, in time order.
    pub fn buckets(&self) -> impl Iterator<Item = &Bucket> {
        self.buckets.iter().filter(|b| b.n > 0)
    }

    /// The number of samples added.
    pub fn samples(&self) -> u64 {
        self.buckets.iter().map(|b| b.n).sum()
    }

    /// Whether every bucket holds one sample (nothing was merged).
    pub fn is_exact(&self) -> bool {
        self.buckets().all(|b| b.n == 1)
    }

    /// The mean line: (middle time \[s\], mean) per bucket.
    pub fn means(&self) -> Vec<(f64, f64)> {
        self.buckets().map(|b| (b.t_mid(), b.mean())).collect()
    }

    /// The band's polygon: the largest values forward in time, then the
    /// smallest backward (each at its bucket's middle time).
    pub fn band(&self) -> Vec<(f64, f64)> {
        let upper = self.buckets().map(|b| (b.t_mid(), b.max));
        let lower: Vec<(f64, f64)> = self.buckets().map(|b| (b.t_mid(), b.min)).collect();
        upper.chain(lower.into_iter().rev()).collect()
    }

    /// The smallest and largest value (None when empty).
    pub fn range(&self) -> Option<(f64, f64)> {
        let lo = self.buckets().map(|b| b.min).fold(f64::INFINITY, f64::min);
        let hi = self
            .buckets()
            .map(|b| b.max)
            .fold(f64::NEG_INFINITY, f64::max);
        (lo <= hi).then_some((lo, hi))
    }

    /// The first and last sample time \[s\] (None when empty).
    pub fn span(&self) -> Option<(f64, f64)> {
        let first = self.buckets().next()?.t_first;
        let last = self.buckets().last()?.t_last;
        Some((first, last))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sampled signal of `n` points at 1 ms with one spike.
    fn signal(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 1e-3;
                (t, if i == n / 3 { 9.0 } else { (t * 7.0).sin() })
            })
            .collect()
    }

    #[test]
    fn the_bucket_count_stays_bounded_whatever_the_length() {
        for n in [10, 1_000, 10_000, 1_000_000] {
            let mut e = Envelope::new(500);
            for (t, y) in signal(n) {
                e.push(t, y);
            }
            let count = e.buckets().count();
            assert!(count <= 1_000, "{n} samples: {count} buckets");
            if n >= 1_000 {
                assert!(count >= 500, "{n} samples: {count} buckets");
            }
            assert_eq!(e.samples(), n as u64);
        }
    }

    #[test]
    fn extremes_and_means_are_those_of_the_samples() {
        let points = signal(123_457);
        let mut e = Envelope::new(300);
        for &(t, y) in &points {
            e.push(t, y);
        }
        let (lo, hi) = e.range().unwrap();
        let true_lo = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert_eq!((lo, hi), (true_lo, 9.0));
        // Each bucket's statistics equal those of the samples in its time range.
        for b in e.buckets() {
            let inside: Vec<f64> = points
                .iter()
                .filter(|p| p.0 >= b.t_first && p.0 <= b.t_last)
                .map(|p| p.1)
                .collect();
            assert_eq!(inside.len() as u64, b.n);
            let mean = inside.iter().sum::<f64>() / inside.len() as f64;
            assert!((b.mean() - mean).abs() < 1e-12);
            assert_eq!(
                b.max,
                inside.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            );
            assert_eq!(b.min, inside.iter().copied().fold(f64::INFINITY, f64::min));
        }
        // The buckets tile the samples in time order.
        let v: Vec<&Bucket> = e.buckets().collect();
        assert!(v.windows(2).all(|w| w[0].t_last < w[1].t_first));
    }

    #[test]
    fn a_short_signal_is_kept_exactly() {
        let mut e = Envelope::new(100);
        for (t, y) in signal(150) {
            e.push(t, y);
        }
        assert!(e.is_exact());
        assert_eq!(e.means().len(), 150);
        assert_eq!(e.band().len(), 300);
    }

    #[test]
    fn non_finite_samples_are_left_out() {
        let mut e = Envelope::new(10);
        e.push(0.0, 1.0);
        e.push(0.001, f64::NAN);
        e.push(0.002, f64::INFINITY);
        e.push(0.003, 2.0);
        assert_eq!(e.samples(), 2);
        assert_eq!(e.range(), Some((1.0, 2.0)));
        assert_eq!(e.span(), Some((0.0, 0.003)));
    }
}
