//! Pseudo-random binary sequence for excitation experiments.

/// A maximum-length PRBS from a linear feedback shift register (taps for 2^n − 1 periods),
/// held for `hold` samples per bit, with values ±amplitude around `offset`.
#[derive(Debug, Clone)]
pub struct Prbs {
    state: u32,
    taps: u32,
    hold: u32,
    count: u32,
    amplitude: f64,
    offset: f64,
    bit: bool,
}

impl Prbs {
    /// A 10-bit register (period 1023 bits); `seed` must give a non-zero state.
    pub fn new(amplitude: f64, offset: f64, hold: u32, seed: u32) -> Self {
        let state = (seed & 0x3ff).max(1);
        Self {
            state,
            taps: (1 << 9) | (1 << 6),
            hold: hold.max(1),
            count: 0,
            amplitude,
            offset,
            bit: true,
        }
    }

    /// The next sample.
    pub fn next_value(&mut self) -> f64 {
        if self.count == 0 {
            let fb = (self.state & self.taps).count_ones() & 1;
            self.state = ((self.state << 1) | fb) & 0x3ff;
            self.bit = fb == 1;
        }
        self.count = (self.count + 1) % self.hold;
        self.offset
            + if self.bit {
                self.amplitude
            } else {
                -self.amplitude
            }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_binary_balanced_and_of_maximal_period() {
        let mut p = Prbs::new(1.0, 0.0, 1, 1);
        let v: Vec<f64> = (0..1023 * 2).map(|_| p.next_value()).collect();
        assert!(v.iter().all(|x| x.abs() == 1.0));
        assert_eq!(&v[..1023], &v[1023..]);
        let ones = v[..1023].iter().filter(|&&x| x > 0.0).count();
        assert_eq!(ones, 512, "a maximal-length sequence has 2^(n−1) ones");
        // no shorter period
        assert!((1..1023).all(|p| v[..1023] != v[p..1023 + p]));
    }
}
