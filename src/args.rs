//! Parsing of command-line values.

use anyhow::{bail, Result};
pub use vs_geometry::parse_pose;

/// Parses a chessboard inner-corner count `COLUMNSxROWS`, e.g. `9x6`.
pub fn parse_board(s: &str) -> Result<vs_features::board::chessboard::BoardSize, String> {
    let (c, r) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected COLUMNSxROWS such as 9x6, got `{s}`"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (2..=64).contains(n))
            .ok_or_else(|| format!("board dimension `{v}` must be a whole number from 2 to 64"))
    };
    Ok(vs_features::board::chessboard::BoardSize {
        columns: parse(c)?,
        rows: parse(r)?,
    })
}

/// Rejects a negative or non-finite value of the named option.
pub fn non_negative(v: f64, name: &str) -> Result<f64> {
    if !(v.is_finite() && v >= 0.0) {
        bail!("{name} must be a finite, non-negative number, got {v}");
    }
    Ok(v)
}

/// A rate in Hz: finite, positive, at most 1 kHz.
pub fn parse_positive_hz(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1000.0 => Ok(v),
        _ => Err(format!("expected a rate in (0, 1000] Hz, got `{s}`")),
    }
}

/// A wait in seconds: finite, positive, at most an hour.
pub fn parse_positive_s(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 3600.0 => Ok(v),
        _ => Err(format!("expected a time in (0, 3600] s, got `{s}`")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vs_geometry::Pose2;

    #[test]
    fn a_wait_is_positive_finite_and_at_most_an_hour() {
        assert_eq!(parse_positive_s(" 2.5 "), Ok(2.5));
        for bad in ["0", "-1", "nan", "inf", "3601", "ten"] {
            assert!(parse_positive_s(bad).unwrap_err().contains(bad), "{bad}");
        }
    }

    #[test]
    fn poses_parse_with_and_without_pi() {
        let p = parse_pose("2, 1, 0.3pi").unwrap();
        assert!((p.theta_rad - 0.3 * std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(parse_pose("1,-2,0.5").unwrap(), Pose2::new(1.0, -2.0, 0.5));
        assert!(parse_pose("1,2").unwrap_err().contains("X,Y,THETA"));
        assert!(parse_pose("1,2pi,3")
            .unwrap_err()
            .contains("Y is not a number"));
        assert!(parse_pose("1,2,nan").is_err());
        assert_eq!(
            parse_board("9x6").unwrap(),
            vs_features::board::chessboard::BoardSize {
                columns: 9,
                rows: 6
            }
        );
        assert!(parse_board("9-6").is_err() && parse_board("1x6").is_err());
    }

    #[test]
    fn rates_must_be_positive_and_at_most_a_kilohertz() {
        assert_eq!(parse_positive_hz(" 10 "), Ok(10.0));
        for bad in ["0", "-1", "nan", "inf", "1000.5", "ten"] {
            assert!(parse_positive_hz(bad).is_err(), "{bad}");
        }
    }
}
