//! ASC → SRDC: the antenna elevation at 20 Hz.

use super::wire::{Reader, Writer};
use super::{ErrorCode, Message, ELEVATION_MAX_UDEG};

/// Type byte of [`AscMessage::Elevation`].
pub const TYPE_ELEVATION: u8 = 0x20;

/// Everything the antenna servo controller sends to the SRDC.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum AscMessage {
    /// 0x20: elevation angle from the antenna's encoders, 0..=90 deg \[µdeg].
    Elevation {
        /// The elevation \[µdeg], 0..=90 000 000.
        elevation_udeg: i32,
    },
}

impl Message for AscMessage {
    fn msg_type(&self) -> u8 {
        TYPE_ELEVATION
    }

    fn parse(msg_type: u8, body: &[u8]) -> Result<Self, ErrorCode> {
        if msg_type != TYPE_ELEVATION {
            return Err(ErrorCode::UnknownType);
        }
        let mut r = Reader::new(body);
        let elevation_udeg = r.i32()?;
        r.finish()?;
        if !(0..=ELEVATION_MAX_UDEG).contains(&elevation_udeg) {
            return Err(ErrorCode::ElevationOutOfRange);
        }
        Ok(AscMessage::Elevation { elevation_udeg })
    }

    fn write_body(&self, w: &mut Writer<'_>) -> Result<(), ErrorCode> {
        match self {
            AscMessage::Elevation { elevation_udeg } => w.i32(*elevation_udeg),
        }
    }
}
