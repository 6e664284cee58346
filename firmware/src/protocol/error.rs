//! The protocol's error codes: one per distinct failure, carried in acknowledgements.

use crate::settings::SettingsError;

/// [`ErrorCode::InvalidSetting`] codes are this plus the setting's [`SettingsError`] code.
const SETTING_CODES: u8 = 64;

/// Why a frame or a request was refused. `#[repr(u8)]`: the discriminant is the wire value
/// carried in an [`Ack`](super::Ack) (0 on the wire means "accepted" and is not an error code).
///
/// Codes 1-7 (and 15, the elevation message's range) are found by the codec, one frame on its
/// own; 8-14 and 17 by the table download, which needs the download's state; 16 on the encoder
/// side only; 18-22 by the settings download; 32-34 by the controller's own checks (travel,
/// mode, interlocks), which need its settings and state; 65-96 name the setting a committed
/// settings download got wrong (64 + its [`SettingsError`] code). A refused frame changes
/// nothing in the controller (PROTOCOL.md §6, §7 and §10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum ErrorCode {
    /// The frame's CRC-16 does not match its contents.
    BadCrc = 1,
    /// The byte stuffing is broken (a 0x00 delimiter arrived inside a COBS block).
    BadFraming = 2,
    /// The decoded frame is longer than [`MAX_PAYLOAD`](super::MAX_PAYLOAD); dropped whole.
    FrameTooLong = 3,
    /// The frame is shorter than a header plus CRC, or its body does not have exactly the length
    /// its message type requires (truncated or padded).
    BadLength = 4,
    /// The message type is not one this link accepts.
    UnknownType = 5,
    /// A field holds a value outside its documented range (enum value, count, angle, index).
    FieldOutOfRange = 6,
    /// The sequence number is not newer than the last accepted one (replayed, duplicated or
    /// reordered frame).
    StaleSequence = 7,
    /// A table chunk or commit arrived without a table begin.
    TableNotBegun = 8,
    /// A table chunk's first index is not the next expected point index.
    ChunkOutOfOrder = 9,
    /// The table's elevations are not strictly increasing (after conversion to the internal
    /// 2⁻¹⁶ deg resolution).
    TableNotIncreasing = 10,
    /// A table offset lies outside the travel limits the loader was given.
    TableOffsetOutsideTravel = 11,
    /// Commit before all announced points arrived.
    TableIncomplete = 12,
    /// The whole-table CRC-32 computed over the received points differs from the announced one.
    TableCrcMismatch = 13,
    /// A table point's elevation lies outside 0-90 deg.
    TableElevationOutOfRange = 14,
    /// An elevation sample (or an elevation given to the table) lies outside 0-90 deg.
    ElevationOutOfRange = 15,
    /// The encoder's output buffer has no room for the frame; nothing was written.
    BufferFull = 16,
    /// A table chunk would take the download past the point count its begin announced.
    TableChunkBeyondCount = 17,
    /// A settings chunk or commit arrived without a settings begin.
    SettingsNotBegun = 18,
    /// A settings chunk's first index is not the next expected word index.
    SettingsChunkOutOfOrder = 19,
    /// A settings chunk would take the download past the last word.
    SettingsChunkBeyondCount = 20,
    /// Settings commit before all words arrived.
    SettingsIncomplete = 21,
    /// The CRC-32 computed over the received settings words differs from the announced one.
    SettingsCrcMismatch = 22,
    /// The requested operation is not allowed in the controller's present mode.
    NotAllowedInMode = 32,
    /// A commanded position (or position plus table offset) lies outside the travel limits.
    CommandOutsideTravel = 33,
    /// The request would move an axis while an interlock forbids it.
    InterlockActive = 34,
    /// A committed settings download holds a bad value of this setting (wire: 64 + its code).
    InvalidSetting(SettingsError) = 64,
}

impl ErrorCode {
    /// Every code without a setting attached, in wire order (for tests and documentation); the
    /// [`ErrorCode::InvalidSetting`] codes follow from [`SettingsError::ALL`].
    pub const ALL: [ErrorCode; 25] = [
        ErrorCode::BadCrc,
        ErrorCode::BadFraming,
        ErrorCode::FrameTooLong,
        ErrorCode::BadLength,
        ErrorCode::UnknownType,
        ErrorCode::FieldOutOfRange,
        ErrorCode::StaleSequence,
        ErrorCode::TableNotBegun,
        ErrorCode::ChunkOutOfOrder,
        ErrorCode::TableNotIncreasing,
        ErrorCode::TableOffsetOutsideTravel,
        ErrorCode::TableIncomplete,
        ErrorCode::TableCrcMismatch,
        ErrorCode::TableElevationOutOfRange,
        ErrorCode::ElevationOutOfRange,
        ErrorCode::BufferFull,
        ErrorCode::TableChunkBeyondCount,
        ErrorCode::SettingsNotBegun,
        ErrorCode::SettingsChunkOutOfOrder,
        ErrorCode::SettingsChunkBeyondCount,
        ErrorCode::SettingsIncomplete,
        ErrorCode::SettingsCrcMismatch,
        ErrorCode::NotAllowedInMode,
        ErrorCode::CommandOutsideTravel,
        ErrorCode::InterlockActive,
    ];

    /// The wire value.
    pub const fn code(self) -> u8 {
        match self {
            ErrorCode::BadCrc => 1,
            ErrorCode::BadFraming => 2,
            ErrorCode::FrameTooLong => 3,
            ErrorCode::BadLength => 4,
            ErrorCode::UnknownType => 5,
            ErrorCode::FieldOutOfRange => 6,
            ErrorCode::StaleSequence => 7,
            ErrorCode::TableNotBegun => 8,
            ErrorCode::ChunkOutOfOrder => 9,
            ErrorCode::TableNotIncreasing => 10,
            ErrorCode::TableOffsetOutsideTravel => 11,
            ErrorCode::TableIncomplete => 12,
            ErrorCode::TableCrcMismatch => 13,
            ErrorCode::TableElevationOutOfRange => 14,
            ErrorCode::ElevationOutOfRange => 15,
            ErrorCode::BufferFull => 16,
            ErrorCode::TableChunkBeyondCount => 17,
            ErrorCode::SettingsNotBegun => 18,
            ErrorCode::SettingsChunkOutOfOrder => 19,
            ErrorCode::SettingsChunkBeyondCount => 20,
            ErrorCode::SettingsIncomplete => 21,
            ErrorCode::SettingsCrcMismatch => 22,
            ErrorCode::NotAllowedInMode => 32,
            ErrorCode::CommandOutsideTravel => 33,
            ErrorCode::InterlockActive => 34,
            ErrorCode::InvalidSetting(e) => SETTING_CODES + e.code(),
        }
    }

    /// The code for a wire value; `None` for 0 (accepted) and unassigned values.
    pub fn from_code(code: u8) -> Option<ErrorCode> {
        match code.checked_sub(SETTING_CODES) {
            Some(n) if n > 0 => SettingsError::from_code(n).map(ErrorCode::InvalidSetting),
            _ => ErrorCode::ALL.iter().copied().find(|e| e.code() == code),
        }
    }
}
