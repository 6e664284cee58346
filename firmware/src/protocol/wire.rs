//! Little-endian field readers and writers over byte slices, without panics.
//!
//! Every multi-byte integer of the protocol is little-endian; these two types are the only
//! place that knows it.

use super::ErrorCode;

/// Reads little-endian fields from a message body; running past the end is
/// [`ErrorCode::BadLength`].
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    /// A reader over one message body.
    pub fn new(body: &'a [u8]) -> Self {
        Self { rest: body }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], ErrorCode> {
        let (head, tail) = self
            .rest
            .split_first_chunk::<N>()
            .ok_or(ErrorCode::BadLength)?;
        self.rest = tail;
        Ok(*head)
    }

    /// Reads a `u8`.
    pub fn u8(&mut self) -> Result<u8, ErrorCode> {
        Ok(u8::from_le_bytes(self.take::<1>()?))
    }

    /// Reads a little-endian `u16`.
    pub fn u16(&mut self) -> Result<u16, ErrorCode> {
        Ok(u16::from_le_bytes(self.take::<2>()?))
    }

    /// Reads a little-endian `i16`.
    pub fn i16(&mut self) -> Result<i16, ErrorCode> {
        Ok(i16::from_le_bytes(self.take::<2>()?))
    }

    /// Reads a little-endian `u32`.
    pub fn u32(&mut self) -> Result<u32, ErrorCode> {
        Ok(u32::from_le_bytes(self.take::<4>()?))
    }

    /// Reads a little-endian `i32`.
    pub fn i32(&mut self) -> Result<i32, ErrorCode> {
        Ok(i32::from_le_bytes(self.take::<4>()?))
    }

    /// Succeeds only if the whole body was consumed (a padded body is [`ErrorCode::BadLength`]).
    pub fn finish(self) -> Result<(), ErrorCode> {
        if self.rest.is_empty() {
            Ok(())
        } else {
            Err(ErrorCode::BadLength)
        }
    }
}

/// Writes little-endian fields into a fixed buffer; running out of room is
/// [`ErrorCode::BufferFull`].
pub struct Writer<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl<'a> Writer<'a> {
    /// A writer that fills `buf` from its start.
    pub fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, len: 0 }
    }

    /// Appends raw bytes.
    pub fn bytes(&mut self, data: &[u8]) -> Result<(), ErrorCode> {
        let end = self
            .len
            .checked_add(data.len())
            .ok_or(ErrorCode::BufferFull)?;
        let dst = self
            .buf
            .get_mut(self.len..end)
            .ok_or(ErrorCode::BufferFull)?;
        dst.copy_from_slice(data);
        self.len = end;
        Ok(())
    }

    /// Appends a `u8`.
    pub fn u8(&mut self, v: u8) -> Result<(), ErrorCode> {
        self.bytes(&[v])
    }

    /// Appends a little-endian `u16`.
    pub fn u16(&mut self, v: u16) -> Result<(), ErrorCode> {
        self.bytes(&v.to_le_bytes())
    }

    /// Appends a little-endian `i16`.
    pub fn i16(&mut self, v: i16) -> Result<(), ErrorCode> {
        self.bytes(&v.to_le_bytes())
    }

    /// Appends a little-endian `u32`.
    pub fn u32(&mut self, v: u32) -> Result<(), ErrorCode> {
        self.bytes(&v.to_le_bytes())
    }

    /// Appends a little-endian `i32`.
    pub fn i32(&mut self, v: i32) -> Result<(), ErrorCode> {
        self.bytes(&v.to_le_bytes())
    }

    /// Bytes written so far.
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        self.len
    }

    /// The bytes written so far.
    pub fn written(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}
