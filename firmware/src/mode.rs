//! Operating modes and the rules for changing them.
//!
//! | mode | drives | targets |
//! |---|---|---|
//! | `Off` | disabled, brakes set | follow the measured positions |
//! | `Standby` | enabled, brakes released | held where the jacks were on entry |
//! | `Manual` | enabled | absolute position commands (no table) and jogs |
//! | `Auto` | enabled | position command + offset table at the elevation estimate |
//! | `Fault` | disabled, brakes set | follow the measured positions |
//!
//! A latched safety interlock forces `Fault` in the scan that sees it. `Fault` is left only by
//! an acknowledge that clears every latched bit; the controller then goes to `Off`. The SRC may
//! request off, standby, manual or auto; a request is refused (and changes nothing) with
//! [`ErrorCode::NotAllowedInMode`] from `Fault`, and with [`ErrorCode::InterlockActive`] into a
//! driving mode while a drive is not ready or the e-stop is open, into `Auto` before the
//! first elevation sample, or into `Standby` or `Auto` while an axis is skewed beyond the
//! absolute limit (`tolerances.skew_abs_m`): such an axis is taken back by jogs in `Manual`.

use crate::protocol::ErrorCode;
pub use crate::protocol::Mode;

/// What a mode request needs to know about the cabinet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Readiness {
    /// Every drive reports ready and the e-stop loop is closed.
    pub drives_ready: bool,
    /// The controller has an elevation estimate.
    pub elevation_valid: bool,
    /// No axis's measured skew exceeds the absolute skew limit.
    pub skew_within_limit: bool,
}

/// True in the modes whose drives are enabled.
pub fn drives_enabled(mode: Mode) -> bool {
    matches!(mode, Mode::Standby | Mode::Manual | Mode::Auto)
}

/// Decide a mode request from the SRC.
pub fn request(current: Mode, wanted: Mode, ready: Readiness) -> Result<Mode, ErrorCode> {
    match (current, wanted) {
        (Mode::Fault, _) | (_, Mode::Fault) => Err(ErrorCode::NotAllowedInMode),
        (_, Mode::Off) => Ok(Mode::Off),
        _ if !ready.drives_ready => Err(ErrorCode::InterlockActive),
        (_, Mode::Auto) if !ready.elevation_valid => Err(ErrorCode::InterlockActive),
        (_, Mode::Standby | Mode::Auto) if !ready.skew_within_limit => {
            Err(ErrorCode::InterlockActive)
        }
        (_, w) => Ok(w),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const READY: Readiness = Readiness {
        drives_ready: true,
        elevation_valid: true,
        skew_within_limit: true,
    };

    #[test]
    fn test_mode_requests() {
        assert_eq!(request(Mode::Off, Mode::Standby, READY), Ok(Mode::Standby));
        assert_eq!(request(Mode::Standby, Mode::Auto, READY), Ok(Mode::Auto));
        assert_eq!(request(Mode::Auto, Mode::Manual, READY), Ok(Mode::Manual));
        assert_eq!(request(Mode::Auto, Mode::Off, READY), Ok(Mode::Off));
        assert_eq!(
            request(Mode::Off, Mode::Fault, READY),
            Err(ErrorCode::NotAllowedInMode)
        );
        assert_eq!(
            request(Mode::Fault, Mode::Off, READY),
            Err(ErrorCode::NotAllowedInMode),
            "only an acknowledge leaves fault"
        );
        let not_ready = Readiness {
            drives_ready: false,
            ..READY
        };
        assert_eq!(
            request(Mode::Off, Mode::Manual, not_ready),
            Err(ErrorCode::InterlockActive)
        );
        assert_eq!(request(Mode::Manual, Mode::Off, not_ready), Ok(Mode::Off));
        let no_elev = Readiness {
            elevation_valid: false,
            ..READY
        };
        assert_eq!(
            request(Mode::Standby, Mode::Auto, no_elev),
            Err(ErrorCode::InterlockActive)
        );
        assert_eq!(
            request(Mode::Standby, Mode::Manual, no_elev),
            Ok(Mode::Manual)
        );
        let racked = Readiness {
            skew_within_limit: false,
            ..READY
        };
        for m in [Mode::Standby, Mode::Auto] {
            assert_eq!(
                request(Mode::Off, m, racked),
                Err(ErrorCode::InterlockActive)
            );
        }
        assert_eq!(request(Mode::Off, Mode::Manual, racked), Ok(Mode::Manual));
        assert_eq!(request(Mode::Auto, Mode::Off, racked), Ok(Mode::Off));
    }
}
