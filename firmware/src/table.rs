//! The offset table: y and z offsets of the subreflector as functions of antenna elevation,
//! and its chunked, all-or-nothing download.
//!
//! Gravity bends the antenna as it tilts, so in auto mode the controller adds `y(el)` and
//! `z(el)` from this table to the commanded position (article, section I). The table holds
//! 1..=[`TABLE_MAX_POINTS`] points (91: one per degree of 0-90 deg), strictly increasing in
//! elevation. Between points the offsets are interpolated linearly; outside the first and last
//! point they are held at the end values (no extrapolation); an elevation outside 0-90 deg is
//! refused with [`ErrorCode::ElevationOutOfRange`].
//!
//! # Fixed point
//! Points are stored as [`Degrees`] (`I16F16`, 15.3 µdeg) and [`Metres`] (`I8F24`, 0.0596 µm).
//! Each segment's slopes are computed once when a table is built, as Q32.32 metre-bits per
//! degree-bit in an `i64` (rounded; relative error < 2⁻³² per segment), so a lookup costs one
//! binary search (≤ 7 steps for 91 points), one 64×64-bit multiply per offset and no division.
//! The result is rounded to nearest and clamped to the segment's end values; against an f64
//! interpolation of the same stored points it is within 1 LSB (2⁻²⁴ m ≈ 0.06 µm), far below
//! the 50 µm accuracy of Table 1 (checked by a unit test).

use crc::{Crc, CRC_32_ISO_HDLC};

use crate::protocol::{nm_to_metres, udeg_to_degrees, ErrorCode, TableChunk, TableMessage};
use crate::units::{Degrees, Metres};

/// Most points in a table: one per degree from 0 to 90 deg.
pub const TABLE_MAX_POINTS: usize = 91;

/// Highest elevation a table covers or is asked for (90 deg).
pub const ELEVATION_MAX: Degrees = Degrees::lit("90");

/// The whole-table CRC: CRC-32/ISO-HDLC (the zlib/Ethernet CRC: poly 0x04C11DB7 reflected,
/// init and xorout 0xFFFFFFFF; check value 0xCBF43926 over `"123456789"`), over every point's
/// 12-byte [`TablePoint::to_wire`] encoding in index order.
pub static TABLE_CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// One table point as downloaded (and as written in settings): integer wire units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TablePoint {
    /// Antenna elevation, 0..=90 000 000 [µdeg].
    pub elevation_udeg: i32,
    /// Lateral (y) offset at that elevation [nm].
    pub y_nm: i32,
    /// Axial (z) offset at that elevation [nm].
    pub z_nm: i32,
}

impl TablePoint {
    /// The point's 12-byte wire encoding: elevation, y, z, each `i32` little-endian.
    pub fn to_wire(&self) -> [u8; 12] {
        let mut out = [0u8; 12];
        for (dst, v) in out
            .chunks_exact_mut(4)
            .zip([self.elevation_udeg, self.y_nm, self.z_nm])
        {
            dst.copy_from_slice(&v.to_le_bytes());
        }
        out
    }
}

/// The CRC-32 of a table's points, as announced in a table begin.
pub fn table_crc(points: &[TablePoint]) -> u32 {
    let mut digest = TABLE_CRC.digest();
    for p in points {
        digest.update(&p.to_wire());
    }
    digest.finalize()
}

/// Range every table offset must lie in (inclusive), normally the axis travel limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct OffsetLimits {
    /// Lowest y offset [m].
    pub y_min: Metres,
    /// Highest y offset [m].
    pub y_max: Metres,
    /// Lowest z offset [m].
    pub z_min: Metres,
    /// Highest z offset [m].
    pub z_max: Metres,
}

impl OffsetLimits {
    /// The axis travel of Table 1: y −0.1778..+0.127 m, z −0.1143..+0.10668 m.
    pub const TABLE_1: OffsetLimits = OffsetLimits {
        y_min: Metres::lit("-0.1778"),
        y_max: Metres::lit("0.127"),
        z_min: Metres::lit("-0.1143"),
        z_max: Metres::lit("0.10668"),
    };

    fn contains(&self, y: Metres, z: Metres) -> bool {
        (self.y_min..=self.y_max).contains(&y) && (self.z_min..=self.z_max).contains(&z)
    }
}

/// Interpolated offsets at one elevation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Offsets {
    /// Lateral (y) offset [m].
    pub y: Metres,
    /// Axial (z) offset [m].
    pub z: Metres,
}

/// A stored point with the slopes of the segment that starts at it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Node {
    elevation: Degrees,
    y: Metres,
    z: Metres,
    /// Q32.32 metre-bits per degree-bit to the next node (0 for the last node).
    slope_y_q32: i64,
    slope_z_q32: i64,
}

/// A validated offset table (never empty).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OffsetTable {
    nodes: heapless::Vec<Node, TABLE_MAX_POINTS>,
    crc: u32,
}

fn slope_q32(from: i32, to: i32, de_bits: i32) -> i64 {
    // (Δ · 2³²) / Δel, rounded half away from zero; i128 because Δ · 2³² can reach 2⁶⁴.
    let num = (i128::from(to) - i128::from(from)) << 32;
    let den = i128::from(de_bits.max(1));
    let half = if num < 0 { -(den / 2) } else { den / 2 };
    let q = num.saturating_add(half) / den;
    i64::try_from(q).unwrap_or(if q < 0 { i64::MIN } else { i64::MAX })
}

fn lerp(start: Metres, end: Metres, slope_q32: i64, d_bits: i32) -> Metres {
    // start + slope · d, rounded, then clamped into [start, end] (rounding cannot overshoot).
    let step = (i128::from(slope_q32) * i128::from(d_bits) + (1i128 << 31)) >> 32;
    let raw = i128::from(start.to_bits()).saturating_add(step);
    let (lo, hi) = if start <= end {
        (start, end)
    } else {
        (end, start)
    };
    let clamped = raw.clamp(i128::from(lo.to_bits()), i128::from(hi.to_bits()));
    Metres::from_bits(i32::try_from(clamped).unwrap_or(start.to_bits()))
}

impl OffsetTable {
    /// Builds a table from points, validating the whole of it:
    /// 1..=91 points ([`ErrorCode::FieldOutOfRange`]), every elevation in 0-90 deg
    /// ([`ErrorCode::TableElevationOutOfRange`]), elevations strictly increasing at the stored
    /// resolution ([`ErrorCode::TableNotIncreasing`]), every offset within `limits`
    /// ([`ErrorCode::TableOffsetOutsideTravel`]). The first violation in point order is
    /// reported.
    pub fn new(points: &[TablePoint], limits: &OffsetLimits) -> Result<Self, ErrorCode> {
        if points.is_empty() || points.len() > TABLE_MAX_POINTS {
            return Err(ErrorCode::FieldOutOfRange);
        }
        let mut nodes: heapless::Vec<Node, TABLE_MAX_POINTS> = heapless::Vec::new();
        for p in points {
            if !(0..=crate::protocol::ELEVATION_MAX_UDEG).contains(&p.elevation_udeg) {
                return Err(ErrorCode::TableElevationOutOfRange);
            }
            let node = Node {
                elevation: udeg_to_degrees(p.elevation_udeg),
                y: nm_to_metres(p.y_nm),
                z: nm_to_metres(p.z_nm),
                slope_y_q32: 0,
                slope_z_q32: 0,
            };
            if nodes
                .last()
                .is_some_and(|prev| prev.elevation >= node.elevation)
            {
                return Err(ErrorCode::TableNotIncreasing);
            }
            if !limits.contains(node.y, node.z) {
                return Err(ErrorCode::TableOffsetOutsideTravel);
            }
            nodes.push(node).map_err(|_| ErrorCode::FieldOutOfRange)?;
        }
        // Slopes of each segment, stored at its start node.
        let mut next: Option<Node> = None;
        for node in nodes.iter_mut().rev() {
            if let Some(n) = next {
                let de = n
                    .elevation
                    .to_bits()
                    .saturating_sub(node.elevation.to_bits());
                node.slope_y_q32 = slope_q32(node.y.to_bits(), n.y.to_bits(), de);
                node.slope_z_q32 = slope_q32(node.z.to_bits(), n.z.to_bits(), de);
            }
            next = Some(*node);
        }
        Ok(Self {
            nodes,
            crc: table_crc(points),
        })
    }

    /// The one-point table (0 deg, y 0, z 0): zero offsets at every elevation.
    pub fn flat() -> Self {
        let mut nodes = heapless::Vec::new();
        let zero = TablePoint {
            elevation_udeg: 0,
            y_nm: 0,
            z_nm: 0,
        };
        // Capacity 91 > 1: the push cannot fail.
        let _ = nodes.push(Node {
            elevation: Degrees::ZERO,
            y: Metres::ZERO,
            z: Metres::ZERO,
            slope_y_q32: 0,
            slope_z_q32: 0,
        });
        Self {
            nodes,
            crc: table_crc(&[zero]),
        }
    }

    /// Number of points (1..=91).
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// CRC-32 of the table's points (the value a download of it announces).
    pub fn crc(&self) -> u32 {
        self.crc
    }

    /// The stored points: (elevation, offsets), in increasing elevation.
    pub fn points(&self) -> impl Iterator<Item = (Degrees, Offsets)> + '_ {
        self.nodes
            .iter()
            .map(|n| (n.elevation, Offsets { y: n.y, z: n.z }))
    }

    /// The offsets at `elevation`: linear between points, held beyond the ends.
    /// [`ErrorCode::ElevationOutOfRange`] outside 0-90 deg.
    pub fn offsets_at(&self, elevation: Degrees) -> Result<Offsets, ErrorCode> {
        if elevation < Degrees::ZERO || elevation > ELEVATION_MAX {
            return Err(ErrorCode::ElevationOutOfRange);
        }
        // Nodes at or below the elevation: the segment starts at the last of them.
        let below = self.nodes.partition_point(|n| n.elevation <= elevation);
        let Some(start) = below.checked_sub(1).and_then(|i| self.nodes.get(i)) else {
            // Below the first point (or, impossibly, an empty table): hold the first values.
            let first = self.nodes.first().ok_or(ErrorCode::TableIncomplete)?;
            return Ok(Offsets {
                y: first.y,
                z: first.z,
            });
        };
        let Some(end) = self.nodes.get(below) else {
            // At or beyond the last point: hold its values.
            return Ok(Offsets {
                y: start.y,
                z: start.z,
            });
        };
        let d = elevation
            .to_bits()
            .saturating_sub(start.elevation.to_bits());
        Ok(Offsets {
            y: lerp(start.y, end.y, start.slope_y_q32, d),
            z: lerp(start.z, end.z, start.slope_z_q32, d),
        })
    }
}

/// Receives a table download chunk by chunk; [`Self::commit`] validates it whole.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableLoader {
    /// Announced point count and CRC while a download is open.
    open: Option<(u16, u32)>,
    points: heapless::Vec<TablePoint, TABLE_MAX_POINTS>,
}

impl Default for TableLoader {
    fn default() -> Self {
        Self::new()
    }
}

impl TableLoader {
    /// A loader with no download open.
    pub const fn new() -> Self {
        Self {
            open: None,
            points: heapless::Vec::new(),
        }
    }

    /// Opens a download of `point_count` (1..=91) points whose CRC-32 will be `table_crc`;
    /// discards any download in progress.
    pub fn begin(&mut self, point_count: u16, table_crc: u32) -> Result<(), ErrorCode> {
        if point_count == 0 || usize::from(point_count) > TABLE_MAX_POINTS {
            return Err(ErrorCode::FieldOutOfRange);
        }
        self.points.clear();
        self.open = Some((point_count, table_crc));
        Ok(())
    }

    /// Appends a chunk. It must start at the next expected index
    /// ([`ErrorCode::ChunkOutOfOrder`], e.g. a repeated chunk) and stay within the announced
    /// count ([`ErrorCode::FieldOutOfRange`]); a refused chunk changes nothing, so the sender
    /// can resend the right one.
    pub fn chunk(&mut self, chunk: &TableChunk) -> Result<(), ErrorCode> {
        let (count, _) = self.open.ok_or(ErrorCode::TableNotBegun)?;
        if usize::from(chunk.first_index) != self.points.len() {
            return Err(ErrorCode::ChunkOutOfOrder);
        }
        let end = self.points.len().saturating_add(chunk.points.len());
        if end > usize::from(count) {
            return Err(ErrorCode::FieldOutOfRange);
        }
        self.points
            .extend_from_slice(&chunk.points)
            .map_err(|_| ErrorCode::FieldOutOfRange)
    }

    /// Closes the download and returns the validated table. Errors: no download open
    /// ([`ErrorCode::TableNotBegun`]); points missing ([`ErrorCode::TableIncomplete`], the
    /// download stays open); CRC mismatch ([`ErrorCode::TableCrcMismatch`]) or any error of
    /// [`OffsetTable::new`] (the download is discarded).
    pub fn commit(&mut self, limits: &OffsetLimits) -> Result<OffsetTable, ErrorCode> {
        let (count, crc) = self.open.ok_or(ErrorCode::TableNotBegun)?;
        if self.points.len() < usize::from(count) {
            return Err(ErrorCode::TableIncomplete);
        }
        let result = if table_crc(&self.points) != crc {
            Err(ErrorCode::TableCrcMismatch)
        } else {
            OffsetTable::new(&self.points, limits)
        };
        self.abort();
        result
    }

    /// Discards any download in progress.
    pub fn abort(&mut self) {
        self.open = None;
        self.points.clear();
    }

    /// `(received, announced)` points while a download is open.
    pub fn progress(&self) -> Option<(usize, usize)> {
        self.open
            .map(|(count, _)| (self.points.len(), usize::from(count)))
    }
}

/// The active table and the download that may replace it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableStore {
    active: OffsetTable,
    downloaded: bool,
    loader: TableLoader,
}

impl TableStore {
    /// A store whose active table is `initial` (e.g. [`OffsetTable::flat`] or one from the
    /// settings).
    pub fn new(initial: OffsetTable) -> Self {
        Self {
            active: initial,
            downloaded: false,
            loader: TableLoader::new(),
        }
    }

    /// The table in use.
    pub fn active(&self) -> &OffsetTable {
        &self.active
    }

    /// Whether the table in use came from a download (not the initial one).
    pub fn is_downloaded(&self) -> bool {
        self.downloaded
    }

    /// `(received, announced)` points of a download in progress.
    pub fn loading(&self) -> Option<(usize, usize)> {
        self.loader.progress()
    }

    /// Applies one download message. The active table changes only on a successful commit,
    /// and then in one assignment (between two scans nothing can see a half table).
    pub fn apply(&mut self, msg: &TableMessage, limits: &OffsetLimits) -> Result<(), ErrorCode> {
        match msg {
            TableMessage::Begin {
                point_count,
                table_crc,
            } => self.loader.begin(*point_count, *table_crc),
            TableMessage::Chunk(chunk) => self.loader.chunk(chunk),
            TableMessage::Commit => {
                self.active = self.loader.commit(limits)?;
                self.downloaded = true;
                Ok(())
            }
        }
    }
}
