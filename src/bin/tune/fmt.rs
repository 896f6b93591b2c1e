//! Number formatting for text output.

/// `x` with `sig` significant digits (see [`attune::fmt_num`]).
pub fn num(x: f64, sig: usize) -> String {
    attune::fmt_num(x, sig)
}

#[cfg(test)]
mod tests {
    use super::num;

    #[test]
    fn formats() {
        assert_eq!(num(149.2048337428047, 12), "149.204833743");
        assert_eq!(num(0.00263, 3), "0.00263");
        assert_eq!(num(2.5e-7, 3), "2.50e-7");
        assert_eq!(num(f64::INFINITY, 3), "inf");
    }
}
