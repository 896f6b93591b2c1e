//! Number formatting for text output.

/// `x` with `sig` significant digits: fixed notation for magnitudes in [1e-3, 1e7), scientific
/// otherwise; `inf`/`-inf`/`nan` spelled out.
pub fn num(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..7).contains(&mag) {
        let decimals = (sig as i32 - 1 - mag).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{:.*e}", sig.saturating_sub(1), x)
    }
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
