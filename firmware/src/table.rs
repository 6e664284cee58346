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
//! Points are stored as [`Degrees`] (`I16F16`, 15.3 µdeg) and [`Metres`] (`I8F24`, 0.0596 µm),
//! 12 bytes each. A lookup is a branch-free binary search (≤ 7 steps for 91 points), the
//! segment fraction `f = ⌊d · 2³² / Δel⌋` by four 8-bit steps of the core's 32-bit hardware
//! divide (exact; `Δel ≤ 90° = 2²²·⁵ bits`, so every partial remainder shifted by 8 fits 32
//! bits), and one 64 × 32-bit multiply per offset, rounded to nearest and clamped to the
//! segment's end values. No 64-bit division, no precomputed slopes. Against an f64
//! interpolation of the same stored points the result is within 0.51 LSB (half an LSB of
//! rounding plus the fraction's 2⁻³² truncation; 1 LSB = 2⁻²⁴ m ≈ 0.06 µm), and against the
//! downloaded nm/µdeg values themselves within 0.1 µm — far below the 50 µm accuracy of Table 1
//! (unit tests print the measured worst cases).
//!
//! # Download cost and memory
//! A download is processed as it arrives: each chunk's points are converted, checked and added
//! to the running table CRC in the scan that receives the chunk (at most
//! [`CHUNK_POINTS`](crate::protocol::CHUNK_POINTS) points), straight
//! into the spare half of a double buffer; the commit only compares and flips an index. So no
//! scan does more than one chunk's work, nothing table-sized is ever copied or put on the
//! stack, and [`TableStore`] holds two 1.1 KB tables.

use crc::{Crc, CRC_32_ISO_HDLC};

use crate::protocol::{ErrorCode, TableChunk, TableMessage};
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
    /// Antenna elevation, 0..=90 000 000 \[µdeg].
    pub elevation_udeg: i32,
    /// Lateral (y) offset at that elevation \[nm].
    pub y_nm: i32,
    /// Axial (z) offset at that elevation \[nm].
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
pub struct OffsetLimits {
    /// Lowest y offset \[m].
    pub y_min: Metres,
    /// Highest y offset \[m].
    pub y_max: Metres,
    /// Lowest z offset \[m].
    pub z_min: Metres,
    /// Highest z offset \[m].
    pub z_max: Metres,
}

impl OffsetLimits {
    /// True when every offset within `other` is within `self` too.
    pub fn encloses(&self, other: &OffsetLimits) -> bool {
        self.y_min <= other.y_min
            && self.y_max >= other.y_max
            && self.z_min <= other.z_min
            && self.z_max >= other.z_max
    }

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
pub struct Offsets {
    /// Lateral (y) offset \[m].
    pub y: Metres,
    /// Axial (z) offset \[m].
    pub z: Metres,
}

/// A stored point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Node {
    elevation: Degrees,
    y: Metres,
    z: Metres,
}

/// A validated offset table (never empty once built by [`OffsetTable::new`] or
/// [`OffsetTable::flat`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OffsetTable {
    nodes: heapless::Vec<Node, TABLE_MAX_POINTS>,
    crc: u32,
}

/// `⌊d · 2³² / de⌋` for `d < de ≤ 2²³`, by long division in 8-bit digits on the 32-bit
/// hardware divider (each partial remainder is below `de`, so shifted by 8 it fits 31 bits).
fn fraction_q32(d: u32, de: u32) -> u32 {
    let mut q: u32 = 0;
    let mut r = d;
    for _ in 0..4 {
        let n = r << 8;
        q = (q << 8) | n.checked_div(de).unwrap_or(0);
        r = n.checked_rem(de).unwrap_or(0);
    }
    q
}

/// `start + (end − start) · f / 2³²`, rounded to nearest, within `[start, end]`.
fn lerp(start: Metres, end: Metres, f_q32: u32) -> Metres {
    let (a, b) = (start.to_bits(), end.to_bits());
    let Some(span) = b.checked_sub(a) else {
        // Ends more than 128 m apart (never for offsets within travel): 65-bit product.
        return lerp_wide(a, b, f_q32);
    };
    // |span · f| < 2⁶³. The rounded quotient lies between 0 and `span` (f < 2³²), so
    // `a + step` lies between `a` and `b`: the cast and the add are exact, and the clamp
    // only states it. (32-bit arithmetic: ~12 instructions, against ~48 in i128.)
    let step = ((i64::from(span) * i64::from(f_q32) + (1i64 << 31)) >> 32) as i32;
    Metres::from_bits(a.wrapping_add(step).clamp(a.min(b), a.max(b)))
}

/// [`lerp`] for ends whose difference does not fit an `i32`.
fn lerp_wide(a: i32, b: i32, f_q32: u32) -> Metres {
    let (a, b) = (i64::from(a), i64::from(b));
    let step = (i128::from(b - a) * i128::from(f_q32) + (1i128 << 31)) >> 32;
    let clamped = i128::from(a)
        .saturating_add(step)
        .clamp(i128::from(a.min(b)), i128::from(a.max(b)));
    Metres::from_bits(i32::try_from(clamped).unwrap_or(0))
}

/// Converts and checks one point against the previous node, appending it to `nodes` (which the
/// caller guarantees has room). The first violation in point order is kept in `first_error`:
/// elevation outside 0-90 deg, then not strictly increasing, then an offset outside `limits`.
fn push_point(
    nodes: &mut heapless::Vec<Node, TABLE_MAX_POINTS>,
    first_error: &mut Option<ErrorCode>,
    p: &TablePoint,
    limits: &OffsetLimits,
) {
    let node = Node {
        elevation: Degrees::from_udeg(p.elevation_udeg),
        y: Metres::from_nm(p.y_nm),
        z: Metres::from_nm(p.z_nm),
    };
    let error = if !(0..=crate::protocol::ELEVATION_MAX_UDEG).contains(&p.elevation_udeg) {
        Some(ErrorCode::TableElevationOutOfRange)
    } else if nodes
        .last()
        .is_some_and(|prev| prev.elevation >= node.elevation)
    {
        Some(ErrorCode::TableNotIncreasing)
    } else if !limits.contains(node.y, node.z) {
        Some(ErrorCode::TableOffsetOutsideTravel)
    } else {
        None
    };
    if first_error.is_none() {
        *first_error = error;
    }
    if nodes.push(node).is_err() && first_error.is_none() {
        *first_error = Some(ErrorCode::FieldOutOfRange);
    }
}

/// A CRC-32/ISO-HDLC digest that continues a finished CRC `so_far` (0 for no bytes yet): a
/// download's CRC is kept chunk by chunk, never over the whole at once.
pub(crate) fn crc32_resume(so_far: u32) -> crc::Digest<'static, u32> {
    // ISO-HDLC is reflected with final XOR 0xFFFFFFFF: the register behind a finished value v
    // is v ^ 0xFFFFFFFF, and `digest_with_initial` reflects the value it is given.
    TABLE_CRC.digest_with_initial((so_far ^ 0xFFFF_FFFF).reverse_bits())
}

/// CRC-32 of `points` appended to a table CRC `so_far` (0 for the empty table).
fn crc_continue(so_far: u32, points: &[TablePoint]) -> u32 {
    let mut digest = crc32_resume(so_far);
    for p in points {
        digest.update(&p.to_wire());
    }
    digest.finalize()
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
        let mut nodes = heapless::Vec::new();
        let mut first_error = None;
        for p in points {
            push_point(&mut nodes, &mut first_error, p, limits);
        }
        match first_error {
            Some(e) => Err(e),
            None => Ok(Self {
                nodes,
                crc: table_crc(points),
            }),
        }
    }

    /// The one-point table (0 deg, y 0, z 0): zero offsets at every elevation.
    pub fn flat() -> Self {
        let zero = TablePoint {
            elevation_udeg: 0,
            y_nm: 0,
            z_nm: 0,
        };
        let mut nodes = heapless::Vec::new();
        // Capacity 91 > 1: the push cannot fail.
        let _ = nodes.push(Node {
            elevation: Degrees::ZERO,
            y: Metres::ZERO,
            z: Metres::ZERO,
        });
        Self {
            nodes,
            crc: table_crc(&[zero]),
        }
    }

    /// A table with no points: only ever the spare half of a [`TableStore`].
    const fn empty() -> Self {
        Self {
            nodes: heapless::Vec::new(),
            crc: 0,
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

    /// True when every point's offsets lie within `limits` (inclusive), as a download is
    /// checked: new travel limits must still hold the active table.
    pub fn fits(&self, limits: &OffsetLimits) -> bool {
        self.points().all(|(_, o)| {
            o.y >= limits.y_min && o.y <= limits.y_max && o.z >= limits.z_min && o.z <= limits.z_max
        })
    }

    /// The offsets at `elevation`: linear between points, held beyond the ends.
    /// [`ErrorCode::ElevationOutOfRange`] outside 0-90 deg.
    pub fn offsets_at(&self, elevation: Degrees) -> Result<Offsets, ErrorCode> {
        check_elevation(elevation)?;
        self.interpolate(elevation, self.nodes_below(elevation))
    }

    /// [`Self::offsets_at`], bit for bit, with a guess of where `elevation` lies: `segment`,
    /// what the last call returned. Returns the offsets and the segment to pass next time.
    /// The elevation moves a few millidegrees a scan, so the segment is usually the last
    /// one or the next: two compares instead of the binary search (~60 instructions at 91
    /// points). A wrong guess costs only the compares, whatever its value.
    pub fn offsets_near(
        &self,
        elevation: Degrees,
        segment: usize,
    ) -> Result<(Offsets, usize), ErrorCode> {
        check_elevation(elevation)?;
        let below = [segment, segment.wrapping_add(1)]
            .into_iter()
            .find(|&i| self.splits_at(i, elevation))
            .unwrap_or_else(|| self.nodes_below(elevation));
        Ok((self.interpolate(elevation, below)?, below))
    }

    /// How many nodes lie at or below `elevation` (the segment starts at the last of them).
    fn nodes_below(&self, elevation: Degrees) -> usize {
        self.nodes.partition_point(|n| n.elevation <= elevation)
    }

    /// True when exactly `below` nodes lie at or below `elevation`: [`Self::nodes_below`]'s
    /// answer checked in two compares (the elevations strictly increase).
    fn splits_at(&self, below: usize, elevation: Degrees) -> bool {
        below <= self.nodes.len()
            && below
                .checked_sub(1)
                .is_none_or(|i| self.nodes.get(i).is_some_and(|n| n.elevation <= elevation))
            && self
                .nodes
                .get(below)
                .is_none_or(|n| n.elevation > elevation)
    }

    /// The offsets at `elevation` with `below` nodes at or below it.
    fn interpolate(&self, elevation: Degrees, below: usize) -> Result<Offsets, ErrorCode> {
        let Some(start) = below.checked_sub(1).and_then(|i| self.nodes.get(i)) else {
            // Below the first point (or, never for an active table, an empty one).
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
        // 0 ≤ d < de ≤ 90 · 2¹⁶ (both elevations in 0-90 deg, strictly increasing).
        let d = elevation.to_bits().abs_diff(start.elevation.to_bits());
        let de = end.elevation.to_bits().abs_diff(start.elevation.to_bits());
        let f = fraction_q32(d, de);
        Ok(Offsets {
            y: lerp(start.y, end.y, f),
            z: lerp(start.z, end.z, f),
        })
    }
}

/// [`ErrorCode::ElevationOutOfRange`] outside 0-90 deg.
fn check_elevation(elevation: Degrees) -> Result<(), ErrorCode> {
    if elevation < Degrees::ZERO || elevation > ELEVATION_MAX {
        Err(ErrorCode::ElevationOutOfRange)
    } else {
        Ok(())
    }
}

/// A download in progress: what the begin announced and what the chunks brought so far.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Download {
    count: u16,
    crc_expected: u32,
    /// CRC-32 of the points received so far.
    crc_so_far: u32,
    /// First content violation among the points received so far (reported at commit).
    first_error: Option<ErrorCode>,
}

/// The active table and the download that may replace it (double-buffered).
///
/// Download protocol (see PROTOCOL.md §3): [`TableMessage::Begin`] opens a download of
/// 1..=91 points with their CRC-32, discarding any other; each [`TableMessage::Chunk`] must
/// start at the next expected index ([`ErrorCode::ChunkOutOfOrder`], e.g. a repeated chunk) and
/// stay within the announced count ([`ErrorCode::TableChunkBeyondCount`]) — a refused chunk changes
/// nothing, so the sender resends the right one; [`TableMessage::Commit`] checks, in order, that
/// a download is open ([`ErrorCode::TableNotBegun`]), complete ([`ErrorCode::TableIncomplete`]:
/// the download stays open), matches its CRC ([`ErrorCode::TableCrcMismatch`]) and is a valid
/// table (the errors of [`OffsetTable::new`], first bad point in index order); on any error but
/// `TableIncomplete` the download is discarded. Only a successful commit changes the active
/// table, by flipping which buffer is active.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableStore {
    tables: [OffsetTable; 2],
    /// Which of `tables` is active (the other one receives downloads).
    second_active: bool,
    downloaded: bool,
    download: Option<Download>,
}

impl TableStore {
    /// A store whose active table is `initial` (e.g. [`OffsetTable::flat`] or one from the
    /// settings).
    pub fn new(initial: OffsetTable) -> Self {
        Self {
            tables: [initial, OffsetTable::empty()],
            second_active: false,
            downloaded: false,
            download: None,
        }
    }

    /// The table in use.
    pub fn active(&self) -> &OffsetTable {
        let [first, second] = &self.tables;
        if self.second_active {
            second
        } else {
            first
        }
    }

    fn spare(&mut self) -> &mut OffsetTable {
        let [first, second] = &mut self.tables;
        if self.second_active {
            first
        } else {
            second
        }
    }

    /// Whether the table in use came from a download (not the initial one).
    pub fn is_downloaded(&self) -> bool {
        self.downloaded
    }

    /// `(received, announced)` points of a download in progress.
    pub fn loading(&self) -> Option<(usize, usize)> {
        let [first, second] = &self.tables;
        let spare = if self.second_active { first } else { second };
        self.download.map(|d| (spare.len(), usize::from(d.count)))
    }

    /// Applies one download message (see the type's docs). `Err` leaves the active table as it
    /// was.
    pub fn apply(&mut self, msg: &TableMessage, limits: &OffsetLimits) -> Result<(), ErrorCode> {
        match msg {
            TableMessage::Begin {
                point_count,
                table_crc,
            } => self.begin(*point_count, *table_crc),
            TableMessage::Chunk(chunk) => self.chunk(chunk, limits),
            TableMessage::Commit => {
                let result = self.commit();
                match result {
                    Ok(()) => {
                        crate::log_info!(
                            "offset table committed: {=usize} points",
                            self.active().len()
                        )
                    }
                    Err(code) => crate::log_warn!("offset table commit refused: {}", code),
                }
                result
            }
        }
    }

    fn begin(&mut self, point_count: u16, table_crc: u32) -> Result<(), ErrorCode> {
        if point_count == 0 || usize::from(point_count) > TABLE_MAX_POINTS {
            return Err(ErrorCode::FieldOutOfRange);
        }
        self.spare().nodes.clear();
        self.download = Some(Download {
            count: point_count,
            crc_expected: table_crc,
            crc_so_far: 0,
            first_error: None,
        });
        Ok(())
    }

    fn chunk(&mut self, chunk: &TableChunk, limits: &OffsetLimits) -> Result<(), ErrorCode> {
        let mut download = self.download.ok_or(ErrorCode::TableNotBegun)?;
        let spare = self.spare();
        if usize::from(chunk.first_index) != spare.nodes.len() {
            return Err(ErrorCode::ChunkOutOfOrder);
        }
        let end = spare.nodes.len().saturating_add(chunk.points.len());
        if end > usize::from(download.count) {
            return Err(ErrorCode::TableChunkBeyondCount);
        }
        for p in &chunk.points {
            push_point(&mut spare.nodes, &mut download.first_error, p, limits);
        }
        download.crc_so_far = crc_continue(download.crc_so_far, &chunk.points);
        self.download = Some(download);
        Ok(())
    }

    fn commit(&mut self) -> Result<(), ErrorCode> {
        let download = self.download.ok_or(ErrorCode::TableNotBegun)?;
        if self.spare().nodes.len() < usize::from(download.count) {
            return Err(ErrorCode::TableIncomplete);
        }
        self.download = None;
        if download.crc_so_far != download.crc_expected {
            self.spare().nodes.clear();
            return Err(ErrorCode::TableCrcMismatch);
        }
        if let Some(e) = download.first_error {
            self.spare().nodes.clear();
            return Err(e);
        }
        self.spare().crc = download.crc_so_far;
        self.second_active = !self.second_active;
        self.downloaded = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use crate::protocol::{
        Decoder, Message, PositionCommand, RotationCommand, SrcMessage, DEFAULT_RESYNC_AFTER_US,
        MAX_FRAME,
    };
    use proptest::prelude::*;
    use std::prelude::rust_2021::*;
    use std::vec;

    const LIMITS: OffsetLimits = OffsetLimits::TABLE_1;

    fn p(elevation_udeg: i32, y_nm: i32, z_nm: i32) -> TablePoint {
        TablePoint {
            elevation_udeg,
            y_nm,
            z_nm,
        }
    }

    /// A gravity-like focus curve, one point per degree (illustrative numbers, not the
    /// antenna's).
    fn focus_curve() -> Vec<TablePoint> {
        (0..=90)
            .map(|d: i32| {
                let el = f64::from(d).to_radians();
                p(
                    d * 1_000_000,
                    (20e6 * el.cos() - 10e6) as i32,
                    (30e6 * (el.sin() - 0.5_f64.sqrt())) as i32,
                )
            })
            .collect()
    }

    /// f64 interpolation of the stored points (the reference).
    fn reference(t: &OffsetTable, el: f64) -> (f64, f64) {
        let pts: Vec<(f64, f64, f64)> = t
            .points()
            .map(|(e, o)| (e.to_f64(), o.y.to_f64(), o.z.to_f64()))
            .collect();
        let first = pts[0];
        let last = pts[pts.len() - 1];
        if el <= first.0 {
            return (first.1, first.2);
        }
        if el >= last.0 {
            return (last.1, last.2);
        }
        let i = pts.iter().rposition(|q| q.0 <= el).unwrap();
        let (a, b) = (pts[i], pts[i + 1]);
        let f = (el - a.0) / (b.0 - a.0);
        (a.1 + f * (b.1 - a.1), a.2 + f * (b.2 - a.2))
    }

    const LSB_M: f64 = 1.0 / (1u64 << 24) as f64;
    /// The stated bound: half an LSB of rounding plus the fraction's truncation.
    const BOUND_M: f64 = 0.51 * LSB_M;

    fn max_error(t: &OffsetTable, step_bits: usize) -> f64 {
        let mut worst: f64 = 0.0;
        for bits in (0..=ELEVATION_MAX.to_bits()).step_by(step_bits) {
            let el = Degrees::from_bits(bits);
            let o = t.offsets_at(el).unwrap();
            let (y, z) = reference(t, el.to_f64());
            worst = worst
                .max((o.y.to_f64() - y).abs())
                .max((o.z.to_f64() - z).abs());
        }
        worst
    }

    #[test]
    fn interpolation_within_one_lsb_of_f64() {
        let t = OffsetTable::new(&focus_curve(), &LIMITS).unwrap();
        let worst = max_error(&t, 13);
        std::eprintln!(
            "focus curve: worst |fixed - f64| = {worst:e} m ({} LSB)",
            worst / LSB_M
        );
        assert!(worst <= BOUND_M, "worst {worst:e} m > {BOUND_M:e} m");
        // Steep, uneven segments: full travel within 0.001 deg, then a long flat one.
        let steep = [
            p(0, -177_800_000, 106_680_000),
            p(1_000, 127_000_000, -114_300_000),
            p(45_000_000, 127_000_000, -114_300_000),
            p(45_000_016, -177_800_000, 0),
            p(90_000_000, 0, 106_680_000),
        ];
        let t = OffsetTable::new(&steep, &LIMITS).unwrap();
        let worst = max_error(&t, 1).max(max_error(&t, 7));
        std::eprintln!(
            "steep table: worst |fixed - f64| = {worst:e} m ({} LSB)",
            worst / LSB_M
        );
        assert!(worst <= BOUND_M, "steep: worst {worst:e} m");
    }

    #[test]
    fn against_the_wire_values_the_error_is_sub_micrometre() {
        // Versus an f64 interpolation of the downloaded nm/µdeg values themselves (so including
        // the quantisation of the points): below 0.1 µm on the focus curve.
        let pts = focus_curve();
        let t = OffsetTable::new(&pts, &LIMITS).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..=9000 {
            let el_udeg = k * 10_000;
            let el = Degrees::from_udeg(el_udeg);
            let o = t.offsets_at(el).unwrap();
            let e = el.to_f64() * 1e6;
            let i = (el_udeg / 1_000_000).min(89) as usize;
            let (a, b) = (pts[i], pts[i + 1]);
            let f =
                (e - f64::from(a.elevation_udeg)) / f64::from(b.elevation_udeg - a.elevation_udeg);
            let y = (f64::from(a.y_nm) + f * f64::from(b.y_nm - a.y_nm)) * 1e-9;
            let z = (f64::from(a.z_nm) + f * f64::from(b.z_nm - a.z_nm)) * 1e-9;
            worst = worst
                .max((o.y.to_f64() - y).abs())
                .max((o.z.to_f64() - z).abs());
        }
        std::eprintln!("vs the downloaded nm/µdeg values: worst {worst:e} m");
        assert!(worst < 1e-7, "worst {worst:e} m");
    }

    #[test]
    fn nodes_exact_ends_held_range_checked() {
        let pts = [
            p(10_000_000, 1_000_000, -2_000_000),
            p(80_000_000, -500_000, 3_000_000),
        ];
        let t = OffsetTable::new(&pts, &LIMITS).unwrap();
        let at = |deg: i32| t.offsets_at(Degrees::from_f64(f64::from(deg))).unwrap();
        let first = Offsets {
            y: Metres::from_nm(1_000_000),
            z: Metres::from_nm(-2_000_000),
        };
        let last = Offsets {
            y: Metres::from_nm(-500_000),
            z: Metres::from_nm(3_000_000),
        };
        assert_eq!(at(0), first);
        assert_eq!(at(10), first);
        assert_eq!(at(80), last);
        assert_eq!(at(90), last);
        assert_eq!(
            t.offsets_at(-Degrees::DELTA),
            Err(ErrorCode::ElevationOutOfRange)
        );
        assert_eq!(
            t.offsets_at(ELEVATION_MAX + Degrees::DELTA),
            Err(ErrorCode::ElevationOutOfRange)
        );
        let mid = at(45);
        assert!((mid.y.to_f64() - 0.25e-3).abs() <= LSB_M);
        assert!((mid.z.to_f64() - 0.5e-3).abs() <= LSB_M);
    }

    #[test]
    fn fraction_is_exact() {
        let de_max = ELEVATION_MAX.to_bits() as u32;
        for (d, de) in [
            (0, 1),
            (0, de_max),
            (de_max - 1, de_max),
            (1, 3),
            (2, 3),
            (12_345, 65_536),
        ] {
            let exact = ((u64::from(d) << 32) / u64::from(de)) as u32;
            assert_eq!(fraction_q32(d, de), exact, "{d}/{de}");
        }
    }

    #[test]
    fn running_crc_equals_whole_crc() {
        let pts = focus_curve();
        let mut so_far = 0;
        for c in pts.chunks(7) {
            so_far = crc_continue(so_far, c);
        }
        assert_eq!(so_far, table_crc(&pts));
        assert_eq!(crc_continue(0, &[]), table_crc(&[]));
    }

    #[test]
    fn consecutive_downloads_alternate_buffers() {
        let a = focus_curve();
        let b: Vec<TablePoint> = a
            .iter()
            .map(|q| p(q.elevation_udeg, q.z_nm, q.y_nm))
            .collect();
        let mut store = TableStore::new(OffsetTable::flat());
        for (i, pts) in [&a, &b, &a].iter().enumerate() {
            store.apply(&begin(pts), &LIMITS).unwrap();
            for c in chunks(pts) {
                store.apply(&c, &LIMITS).unwrap();
            }
            store.apply(&TableMessage::Commit, &LIMITS).unwrap();
            assert_eq!(
                store.active(),
                &OffsetTable::new(pts, &LIMITS).unwrap(),
                "download {i}"
            );
        }
        // A failed download now leaves the third table, though its buffer held the second.
        store.apply(&begin(&b), &LIMITS).unwrap();
        store.apply(&chunks(&b)[0], &LIMITS).unwrap();
        assert_eq!(
            store.apply(&TableMessage::Commit, &LIMITS),
            Err(ErrorCode::TableIncomplete)
        );
        assert_eq!(store.active(), &OffsetTable::new(&a, &LIMITS).unwrap());
        let size = core::mem::size_of::<TableStore>();
        std::eprintln!("TableStore: {size} bytes");
        assert!(size <= 2 * (TABLE_MAX_POINTS * 12 + 32) + 64, "{size}");
    }

    /// At a node's own elevation (where `offsets_near`'s guess check must see that the node
    /// is at or below, and so in the next segment), on both sides of it, and at the ends,
    /// every guess gives `offsets_at`'s offsets and segment.
    #[test]
    fn offsets_near_at_and_beside_every_node() {
        let t = OffsetTable::new(&focus_curve(), &LIMITS).unwrap();
        let n = t.len();
        for (el, _) in t.points().collect::<Vec<_>>() {
            for e in [el - Degrees::DELTA, el, el + Degrees::DELTA] {
                if e < Degrees::ZERO || e > ELEVATION_MAX {
                    continue;
                }
                let want = t.offsets_at(e).unwrap();
                for guess in 0..=n + 2 {
                    let (o, segment) = t.offsets_near(e, guess).unwrap();
                    assert_eq!((o, segment), (want, t.nodes_below(e)), "{e} guess {guess}");
                }
            }
        }
    }

    proptest! {
        /// A guessed segment, right or wrong, changes nothing but the cost.
        #[test]
        fn offsets_near_is_offsets_at_for_every_guess(
            bits in -1000i32..=ELEVATION_MAX.to_bits() + 1000,
            guess in prop_oneof![0usize..=95, any::<usize>()],
            n in 1usize..=TABLE_MAX_POINTS,
        ) {
            let points: Vec<TablePoint> = (0..n)
                .map(|i| {
                    let i = i32::try_from(i).unwrap();
                    p(i * 1_000_000, (i % 7) * 3_000 - 9_000, 5_000 - (i % 5) * 2_000)
                })
                .collect();
            let t = OffsetTable::new(&points, &LIMITS).unwrap();
            let el = Degrees::from_bits(bits);
            let near = t.offsets_near(el, guess);
            prop_assert_eq!(near.map(|(o, _)| o), t.offsets_at(el));
            if let Ok((_, segment)) = near {
                prop_assert_eq!(segment, t.nodes_below(el));
            }
        }

        /// Exact rounding of the blend over the full `i32` range of both ends.
        #[test]
        fn lerp_is_exact_rounding_of_the_blend(a in any::<i32>(), b in any::<i32>(), f in any::<u32>()) {
            let exact = i128::from(a)
                + (((i128::from(b) - i128::from(a)) * i128::from(f) + (1i128 << 31)) >> 32);
            let got = lerp(Metres::from_bits(a), Metres::from_bits(b), f).to_bits();
            prop_assert_eq!(i128::from(got), exact.clamp(i128::from(a.min(b)), i128::from(a.max(b))));
        }

        #[test]
        fn fraction_is_exact_everywhere(de in 1u32..=5_898_240, num in any::<u32>()) {
            let d = num % de;
            let exact = ((u64::from(d) << 32) / u64::from(de)) as u32;
            prop_assert_eq!(fraction_q32(d, de), exact);
        }
    }

    #[test]
    fn flat_and_single_point_tables() {
        let flat = OffsetTable::flat();
        assert_eq!(flat.len(), 1);
        assert_eq!(flat.crc(), table_crc(&[p(0, 0, 0)]));
        for deg in [0, 30, 90] {
            let o = flat.offsets_at(Degrees::from_f64(f64::from(deg))).unwrap();
            assert_eq!((o.y, o.z), (Metres::ZERO, Metres::ZERO));
        }
        let one = OffsetTable::new(&[p(45_000_000, 7_000, -9_000)], &LIMITS).unwrap();
        assert_eq!(
            one.offsets_at(Degrees::ZERO).unwrap(),
            one.offsets_at(ELEVATION_MAX).unwrap()
        );
    }

    #[test]
    fn validation_error_codes() {
        let ok = p(0, 0, 0);
        let cases: Vec<(Vec<TablePoint>, ErrorCode)> = vec![
            (vec![], ErrorCode::FieldOutOfRange),
            (vec![ok; TABLE_MAX_POINTS + 1], ErrorCode::FieldOutOfRange),
            (vec![p(-1, 0, 0)], ErrorCode::TableElevationOutOfRange),
            (
                vec![ok, p(90_000_001, 0, 0)],
                ErrorCode::TableElevationOutOfRange,
            ),
            (vec![ok, ok], ErrorCode::TableNotIncreasing),
            (
                vec![p(5_000_000, 0, 0), p(4_000_000, 0, 0)],
                ErrorCode::TableNotIncreasing,
            ),
            // 5 µdeg apart: the same at the stored 15.3 µdeg resolution.
            (
                vec![p(1_000_000, 0, 0), p(1_000_005, 0, 0)],
                ErrorCode::TableNotIncreasing,
            ),
            (
                vec![p(0, 127_100_000, 0)],
                ErrorCode::TableOffsetOutsideTravel,
            ),
            (
                vec![p(0, -177_900_000, 0)],
                ErrorCode::TableOffsetOutsideTravel,
            ),
            (
                vec![p(0, 0, 106_780_000)],
                ErrorCode::TableOffsetOutsideTravel,
            ),
            (
                vec![p(0, 0, -114_400_000)],
                ErrorCode::TableOffsetOutsideTravel,
            ),
        ];
        for (pts, code) in cases {
            assert_eq!(OffsetTable::new(&pts, &LIMITS), Err(code), "{pts:?}");
        }
        // The limits themselves are inside.
        assert!(OffsetTable::new(&[p(0, 127_000_000, -114_300_000)], &LIMITS).is_ok());
        assert!(OffsetTable::new(&[p(0, -177_800_000, 106_680_000)], &LIMITS).is_ok());
    }

    fn chunks(points: &[TablePoint]) -> Vec<TableMessage> {
        points
            .chunks(crate::protocol::CHUNK_POINTS)
            .enumerate()
            .map(|(i, c)| {
                TableMessage::Chunk(TableChunk {
                    first_index: (i * crate::protocol::CHUNK_POINTS) as u16,
                    points: heapless::Vec::from_slice(c).unwrap(),
                })
            })
            .collect()
    }

    fn begin(points: &[TablePoint]) -> TableMessage {
        TableMessage::Begin {
            point_count: points.len() as u16,
            table_crc: table_crc(points),
        }
    }

    #[test]
    fn download_in_chunks_swaps_on_commit() {
        let pts = focus_curve();
        let mut store = TableStore::new(OffsetTable::flat());
        store.apply(&begin(&pts), &LIMITS).unwrap();
        for (i, c) in chunks(&pts).iter().enumerate() {
            assert_eq!(
                store.active(),
                &OffsetTable::flat(),
                "untouched until commit"
            );
            store.apply(c, &LIMITS).unwrap();
            assert_eq!(
                store.loading(),
                Some((((i + 1) * crate::protocol::CHUNK_POINTS).min(91), 91))
            );
        }
        store.apply(&TableMessage::Commit, &LIMITS).unwrap();
        assert_eq!(store.active(), &OffsetTable::new(&pts, &LIMITS).unwrap());
        assert_eq!(store.active().crc(), table_crc(&pts));
        assert!(store.is_downloaded());
        assert_eq!(store.loading(), None);
    }

    #[test]
    fn every_download_error_leaves_the_active_table() {
        let old = OffsetTable::new(&[p(0, 1_000, 2_000)], &LIMITS).unwrap();
        let pts = focus_curve();
        let cs = chunks(&pts);
        let fresh = || TableStore::new(old.clone());
        let check = |store: &TableStore| {
            assert_eq!(store.active(), &old);
            assert!(!store.is_downloaded());
        };

        let mut s = fresh();
        assert_eq!(s.apply(&cs[0], &LIMITS), Err(ErrorCode::TableNotBegun));
        assert_eq!(
            s.apply(&TableMessage::Commit, &LIMITS),
            Err(ErrorCode::TableNotBegun)
        );
        check(&s);

        // Out of order (skipped chunk) and repeated chunk: refused, download continues.
        let mut s = fresh();
        s.apply(&begin(&pts), &LIMITS).unwrap();
        assert_eq!(s.apply(&cs[1], &LIMITS), Err(ErrorCode::ChunkOutOfOrder));
        s.apply(&cs[0], &LIMITS).unwrap();
        assert_eq!(s.apply(&cs[0], &LIMITS), Err(ErrorCode::ChunkOutOfOrder));
        assert_eq!(s.loading(), Some((crate::protocol::CHUNK_POINTS, 91)));
        // Commit while incomplete: refused, download kept; finishing it then works.
        assert_eq!(
            s.apply(&TableMessage::Commit, &LIMITS),
            Err(ErrorCode::TableIncomplete)
        );
        check(&s);
        for c in &cs[1..] {
            s.apply(c, &LIMITS).unwrap();
        }
        s.apply(&TableMessage::Commit, &LIMITS).unwrap();
        assert!(s.is_downloaded());

        // More points than announced.
        let mut s = fresh();
        s.apply(&begin(&pts[..crate::protocol::CHUNK_POINTS - 1]), &LIMITS)
            .unwrap();
        assert_eq!(
            s.apply(&cs[0], &LIMITS),
            Err(ErrorCode::TableChunkBeyondCount)
        );
        assert_eq!(s.loading(), Some((0, crate::protocol::CHUNK_POINTS - 1)));
        check(&s);

        // Whole-table CRC mismatch: refused and discarded.
        let mut s = fresh();
        s.apply(
            &TableMessage::Begin {
                point_count: 91,
                table_crc: table_crc(&pts) ^ 1,
            },
            &LIMITS,
        )
        .unwrap();
        for c in &cs {
            s.apply(c, &LIMITS).unwrap();
        }
        assert_eq!(
            s.apply(&TableMessage::Commit, &LIMITS),
            Err(ErrorCode::TableCrcMismatch)
        );
        assert_eq!(s.loading(), None);
        assert_eq!(
            s.apply(&TableMessage::Commit, &LIMITS),
            Err(ErrorCode::TableNotBegun)
        );
        check(&s);

        // Content errors found at commit (CRC right, table wrong).
        for (bad, code) in [
            (vec![p(0, 0, 0), p(0, 0, 0)], ErrorCode::TableNotIncreasing),
            (
                vec![p(0, 0, 0), p(1_000_000, 200_000_000, 0)],
                ErrorCode::TableOffsetOutsideTravel,
            ),
            (
                vec![p(0, 0, 0), p(91_000_000, 0, 0)],
                ErrorCode::TableElevationOutOfRange,
            ),
        ] {
            let mut s = fresh();
            s.apply(&begin(&bad), &LIMITS).unwrap();
            for c in chunks(&bad) {
                s.apply(&c, &LIMITS).unwrap();
            }
            assert_eq!(s.apply(&TableMessage::Commit, &LIMITS), Err(code));
            assert_eq!(s.loading(), None);
            check(&s);
        }

        // A new begin restarts a download in progress.
        let mut s = fresh();
        s.apply(&begin(&pts), &LIMITS).unwrap();
        s.apply(&cs[0], &LIMITS).unwrap();
        let small = [p(0, 0, 0), p(90_000_000, 5_000, 5_000)];
        s.apply(&begin(&small), &LIMITS).unwrap();
        assert_eq!(s.loading(), Some((0, 2)));
        for c in chunks(&small) {
            s.apply(&c, &LIMITS).unwrap();
        }
        s.apply(&TableMessage::Commit, &LIMITS).unwrap();
        assert_eq!(s.active().len(), 2);
    }

    /// The controller's use of the link, reduced to what this property is about: table
    /// messages go to the store, position commands become the setpoint.
    struct Rx {
        decoder: Decoder<SrcMessage>,
        store: TableStore,
        setpoint: Option<PositionCommand>,
    }

    impl Rx {
        fn new() -> Self {
            Self {
                decoder: Decoder::new(DEFAULT_RESYNC_AFTER_US),
                store: TableStore::new(OffsetTable::flat()),
                setpoint: None,
            }
        }

        fn push_all(&mut self, bytes: &[u8]) {
            for &b in bytes {
                let before = (self.store.active().clone(), self.setpoint);
                match self.decoder.push(b, 0) {
                    Some(Ok(r)) => match r.message {
                        SrcMessage::Table(t) => {
                            let applied = self.store.apply(&t, &LIMITS);
                            assert!(applied.is_ok() || self.store.active() == &before.0);
                        }
                        SrcMessage::Position(c) => self.setpoint = Some(c),
                        _ => {}
                    },
                    _ => assert_eq!((self.store.active().clone(), self.setpoint), before),
                }
            }
        }
    }

    fn frames(msgs: &[SrcMessage], first_seq: u16) -> Vec<u8> {
        let mut out = Vec::new();
        for (i, m) in msgs.iter().enumerate() {
            let mut buf = [0u8; MAX_FRAME];
            let n = m
                .encode(first_seq.wrapping_add(i as u16), &mut buf)
                .unwrap();
            out.extend_from_slice(&buf[..n]);
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 128,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x00F1_7AB1),
            ..ProptestConfig::default()
        })]

        /// Random bytes never panic and never change the active table or the setpoint.
        #[test]
        fn random_bytes_change_nothing(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
            let mut rx = Rx::new();
            rx.push_all(&bytes);
            prop_assert_eq!(rx.store.active(), &OffsetTable::flat());
            prop_assert_eq!(rx.setpoint, None);
        }

        /// Arbitrary sequences of well-formed download messages — random counts, indices,
        /// CRCs and points, or (when `honest`) a consistent download — applied to a store: a
        /// refused message never changes the active table, the active table always satisfies
        /// the table invariants, and an honest download that completes becomes the table.
        #[test]
        fn arbitrary_download_messages_keep_the_table_valid(
            ops in proptest::collection::vec(
                (0u8..4, 0u16..100, any::<bool>(),
                 proptest::collection::vec((0i32..=91_000_000, -200_000_000i32..200_000_000,
                                            -200_000_000i32..200_000_000), 1..=crate::protocol::CHUNK_POINTS)),
                1..40),
        ) {
            // Build the messages: kind 0 begin, 1-2 chunk, 3 commit. An honest chunk continues
            // the elevations of the download it belongs to within travel; an honest begin
            // announces exactly the honest chunks that follow it.
            let mut msgs: Vec<(TableMessage, bool)> = Vec::new();
            let mut next_el = 0i32;
            let mut index = 0u16;
            for (kind, n, honest, raw) in &ops {
                let msg = match kind {
                    0 => {
                        next_el = 0;
                        index = 0;
                        TableMessage::Begin { point_count: *n, table_crc: u32::from(*n) }
                    }
                    1 | 2 => {
                        let pts: Vec<TablePoint> = raw
                            .iter()
                            .map(|&(e, y, z)| {
                                if *honest {
                                    next_el = next_el.saturating_add(e % 1_100_000 + 16);
                                    p(next_el, y.clamp(-177_800_000, 127_000_000),
                                      z.clamp(-114_300_000, 106_680_000))
                                } else {
                                    p(e, y, z)
                                }
                            })
                            .collect();
                        let first_index = if *honest { index } else { *n };
                        if *honest {
                            index = index.saturating_add(pts.len() as u16);
                        }
                        TableMessage::Chunk(TableChunk {
                            first_index,
                            points: heapless::Vec::from_slice(&pts).unwrap(),
                        })
                    }
                    _ => TableMessage::Commit,
                };
                msgs.push((msg, *honest));
            }
            for k in 0..msgs.len() {
                if !(matches!(msgs[k].0, TableMessage::Begin { .. }) && msgs[k].1) {
                    continue;
                }
                let mut pts = Vec::new();
                for (m, honest) in &msgs[k + 1..] {
                    match m {
                        TableMessage::Begin { .. } => break,
                        TableMessage::Chunk(c) if *honest => pts.extend_from_slice(&c.points),
                        _ => {}
                    }
                }
                if (1..=TABLE_MAX_POINTS).contains(&pts.len()) {
                    msgs[k].0 = TableMessage::Begin {
                        point_count: pts.len() as u16,
                        table_crc: table_crc(&pts),
                    };
                }
            }

            let mut store = TableStore::new(OffsetTable::flat());
            let mut received: Vec<TablePoint> = Vec::new();
            for (msg, _) in &msgs {
                let before = store.active().clone();
                let result = store.apply(msg, &LIMITS);
                match (msg, &result) {
                    (TableMessage::Begin { .. }, Ok(())) => received.clear(),
                    (TableMessage::Chunk(c), Ok(())) => received.extend_from_slice(&c.points),
                    (TableMessage::Commit, Ok(())) => {
                        prop_assert_eq!(store.active(), &OffsetTable::new(&received, &LIMITS).unwrap());
                    }
                    (_, Err(_)) => prop_assert_eq!(store.active(), &before),
                }
                let pts: Vec<(Degrees, Offsets)> = store.active().points().collect();
                prop_assert!(!pts.is_empty() && pts.len() <= TABLE_MAX_POINTS);
                prop_assert!(pts.windows(2).all(|w| w[0].0 < w[1].0));
                for (e, o) in pts {
                    prop_assert!(e >= Degrees::ZERO && e <= ELEVATION_MAX);
                    prop_assert!(LIMITS.contains(o.y, o.z));
                }
            }
        }

        /// A download damaged anywhere by byte errors or noise ends with either the old table or
        /// exactly the sent one (never a mix), and the setpoint is one that was sent.
        #[test]
        fn damaged_download_is_all_or_nothing(
            n in 1usize..=91,
            slope_nm_per_deg in -1_000_000i32..1_000_000,
            damage in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..4),
            noise in proptest::collection::vec(any::<u8>(), 0..40),
        ) {
            let pts: Vec<TablePoint> = (0..n as i32)
                .map(|i| p(i * 1_000_000, slope_nm_per_deg / 10 * i, -slope_nm_per_deg / 20 * i))
                .collect();
            let cmd = PositionCommand { x_nm: 5, y_nm: 6, z_nm: 7, rotation: RotationCommand::AngleUdeg(8) };
            let mut msgs = vec![SrcMessage::Table(begin(&pts))];
            msgs.extend(chunks(&pts).into_iter().map(SrcMessage::Table));
            msgs.push(SrcMessage::Position(cmd));
            msgs.push(SrcMessage::Table(TableMessage::Commit));
            let mut stream = noise.clone();
            stream.extend(frames(&msgs, 100));
            let clean = damage.is_empty();
            for (pos, x) in damage {
                let len = stream.len();
                stream[pos % len] ^= x;
            }
            let mut rx = Rx::new();
            rx.push_all(&stream);
            let sent = OffsetTable::new(&pts, &LIMITS).unwrap();
            let active = rx.store.active().clone();
            prop_assert!(active == OffsetTable::flat() || active == sent);
            prop_assert!(rx.setpoint.is_none() || rx.setpoint == Some(cmd));
            if clean {
                prop_assert_eq!(active, sent);
            }
        }
    }
}
