//! One field of the thesis ASCII frame: a number as exactly 10 characters of right-aligned,
//! space-padded fixed-point text (`  -12.3456`), written and read without allocating.

/// Width of a field, characters.
pub const FIELD_WIDTH: usize = 10;

/// Why a value cannot be written as a field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum FieldFormatError {
    /// NaN or infinite.
    NonFinite,
    /// Too large in magnitude for 10 characters at this many decimals.
    TooWide,
}

/// The representable range `(min, max)` in wire units of a field with `decimals` decimals:
/// `-9…9.9…` (one character goes to the sign) up to `9…9.9…`.
pub(crate) fn field_range(decimals: u32) -> (f64, f64) {
    let step = 10f64.powi(-(decimals as i32));
    let positive_digits = (FIELD_WIDTH - 1) as i32;
    let max = 10f64.powi(positive_digits - decimals as i32) - step;
    let min = -(10f64.powi(positive_digits - 1 - decimals as i32) - step);
    (min, max)
}

/// Writes `value` (wire units) rounded to `decimals` decimals (at most 7) into `out`.
///
/// Always writes a decimal point and at least one integer digit; a value that rounds to zero is
/// written without a sign. `out` is left untouched on error.
pub(crate) fn format_field(
    value: f64,
    decimals: u32,
    out: &mut [u8; FIELD_WIDTH],
) -> Result<(), FieldFormatError> {
    debug_assert!(decimals <= 7);
    if !value.is_finite() {
        return Err(FieldFormatError::NonFinite);
    }
    let scaled = (value * 10f64.powi(decimals as i32)).round();
    let negative = scaled < 0.0;
    let digits_available = (FIELD_WIDTH - 1 - usize::from(negative)) as i32;
    // `scaled` is finite here unless the product overflowed to infinity, which is refused too.
    if scaled.abs() >= 10f64.powi(digits_available) {
        return Err(FieldFormatError::TooWide);
    }
    // Exact: |scaled| < 1e9 is an integer-valued double.
    let mut magnitude = scaled.abs() as u64;
    let mut text = [b' '; FIELD_WIDTH];
    let mut position = FIELD_WIDTH;
    for _ in 0..decimals {
        position -= 1;
        text[position] = b'0' + (magnitude % 10) as u8;
        magnitude /= 10;
    }
    position -= 1;
    text[position] = b'.';
    loop {
        position -= 1;
        text[position] = b'0' + (magnitude % 10) as u8;
        magnitude /= 10;
        if magnitude == 0 {
            break;
        }
    }
    if negative {
        position -= 1;
        text[position] = b'-';
    }
    *out = text;
    Ok(())
}

/// Reads a field: leading spaces, an optional `+` or `-`, then digits with exactly one `.` and
/// at least one digit, filling the field to its last character. `None` for anything else
/// (trailing spaces, a second sign or point, letters, `nan`, `inf`, a newline, a header line).
pub(crate) fn parse_field(field: &[u8; FIELD_WIDTH]) -> Option<f64> {
    let start = field.iter().position(|&byte| byte != b' ')?;
    let body = &field[start..];
    let unsigned = match body.first() {
        Some(b'+' | b'-') => &body[1..],
        _ => body,
    };
    let mut points = 0;
    let mut digits = 0;
    for &byte in unsigned {
        match byte {
            b'0'..=b'9' => digits += 1,
            b'.' => points += 1,
            _ => return None,
        }
    }
    if points != 1 || digits == 0 {
        return None;
    }
    // ASCII by the loop above, and at most 10 characters: the parse is exact and finite.
    let text = core::str::from_utf8(body).ok()?;
    text.parse::<f64>().ok().filter(|value| value.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn formatted(value: f64, decimals: u32) -> String {
        let mut out = [0u8; FIELD_WIDTH];
        format_field(value, decimals, &mut out).unwrap();
        String::from_utf8(out.to_vec()).unwrap()
    }

    #[test]
    #[allow(clippy::approx_constant)] // π rounded to 7 decimals, on purpose
    fn fields_are_right_aligned_fixed_point() {
        assert_eq!(formatted(-12.3456, 4), "  -12.3456");
        assert_eq!(formatted(0.0174533, 7), " 0.0174533");
        assert_eq!(formatted(198.5, 4), "  198.5000");
        assert_eq!(formatted(-0.00004, 4), "    0.0000");
        assert_eq!(formatted(-0.00005, 4), "   -0.0001");
        assert_eq!(formatted(-3.14159265, 7), "-3.1415927");
        assert_eq!(formatted(99999.9999, 4), "99999.9999");
        assert_eq!(formatted(-9999.9999, 4), "-9999.9999");
    }

    #[test]
    fn too_wide_and_non_finite_values_are_refused() {
        let mut out = [b'x'; FIELD_WIDTH];
        assert_eq!(format_field(-10_000.0, 4, &mut out), Err(FieldFormatError::TooWide));
        assert_eq!(format_field(99999.99996, 4, &mut out), Err(FieldFormatError::TooWide));
        assert_eq!(format_field(f64::NAN, 4, &mut out), Err(FieldFormatError::NonFinite));
        assert_eq!(out, [b'x'; FIELD_WIDTH], "untouched on error");
        let (min, max) = field_range(4);
        assert!((min + 9999.9999).abs() < 1e-9 && (max - 99999.9999).abs() < 1e-9);
    }

    #[test]
    fn parsing_accepts_fixed_point_only() {
        let parse = |text: &str| parse_field(text.as_bytes().try_into().unwrap());
        assert_eq!(parse("  -12.3456"), Some(-12.3456));
        assert_eq!(parse(" 0.0174533"), Some(0.0174533));
        assert_eq!(parse("   +1.5000"), Some(1.5));
        assert_eq!(parse("        .5"), Some(0.5));
        assert_eq!(parse("        5."), Some(5.0));
        assert_eq!(parse("       -.5"), Some(-0.5));
        for bad in [
            "0000000000",
            "  12.3456 ",
            "  1 2.3456",
            "  --1.0000",
            "  -1.00.00",
            "         .",
            "       nan",
            "       inf",
            "  1e5.0000",
            "          ",
            "  12,34560",
            "  -1.000\n0",
            "   1.0-000",
        ] {
            assert_eq!(parse(bad), None, "{bad:?}");
        }
    }
}
