//! The settings download's staging area: begin (layout and CRC), chunks of words in index
//! order, commit. It mirrors the table download ([`crate::table::TableStore`]): a chunk out of
//! order or before a begin is refused and changes nothing; a commit before the last word is
//! refused and keeps the download; any other refused commit (CRC, a bad field) ends it, so the
//! SRC starts again from its begin. A commit that passes keeps the validated words until the
//! controller takes them ([`SettingsDownload::take_validated`], in the next scan or before the
//! next frame) and decides whether the set may be applied (PROTOCOL.md §10).

use super::wire::{decode, settings_crc, to_words, SETTINGS_WORDS};
use super::{DacGains, Settings};
use crate::protocol::{ErrorCode, SettingsMessage, SETTINGS_CHUNK_WORDS};
use crate::table::crc32_resume;

/// Words received so far and the CRC the begin announced.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SettingsDownload {
    words: [i32; SETTINGS_WORDS],
    received: usize,
    /// CRC of the words received so far, kept chunk by chunk (so the commit scan does not
    /// pay for all 200 bytes at once).
    crc_so_far: u32,
    crc_expected: Option<u32>,
    /// The DAC gains of the words a commit validated (`None`: none validated, or the
    /// controller took them).
    validated: Option<DacGains>,
}

impl Default for SettingsDownload {
    fn default() -> Self {
        Self {
            words: [0; SETTINGS_WORDS],
            received: 0,
            crc_so_far: 0,
            crc_expected: None,
            validated: None,
        }
    }
}

impl SettingsDownload {
    /// True between an accepted begin and the commit that ends it, and while a validated
    /// commit waits to be taken.
    pub fn in_progress(&self) -> bool {
        self.crc_expected.is_some() || self.validated.is_some()
    }

    /// Applies a begin, a chunk or a commit. `Ok(true)`: a commit whose set is converted and
    /// validated ([`super::wire::from_words`]); take it with [`Self::take_validated`].
    pub fn apply(&mut self, msg: &SettingsMessage) -> Result<bool, ErrorCode> {
        match msg {
            SettingsMessage::Begin { crc } => {
                self.validated = None;
                self.received = 0;
                self.crc_so_far = 0;
                self.crc_expected = Some(*crc);
                Ok(false)
            }
            SettingsMessage::Chunk { first_index, words } => {
                if self.crc_expected.is_none() {
                    return Err(ErrorCode::SettingsNotBegun);
                }
                if usize::from(*first_index) != self.received {
                    return Err(ErrorCode::SettingsChunkOutOfOrder);
                }
                let end = self.received.saturating_add(words.len());
                let slot = self
                    .words
                    .get_mut(self.received..end)
                    .ok_or(ErrorCode::SettingsChunkBeyondCount)?;
                for (d, w) in slot.iter_mut().zip(words) {
                    *d = *w;
                }
                let mut digest = crc32_resume(self.crc_so_far);
                for w in words {
                    digest.update(&w.to_le_bytes());
                }
                self.crc_so_far = digest.finalize();
                self.received = end;
                Ok(false)
            }
            SettingsMessage::Commit => self.commit().map(|()| true),
        }
    }

    /// The set the last commit validated and the DAC gains its validation computed, once
    /// (`None`: none is waiting). Converting the words again costs less than keeping a second
    /// `Settings`; keeping the gains spares the scan that applies the set three 64-bit
    /// quotients.
    pub fn take_validated(&mut self) -> Option<(Settings, DacGains)> {
        let gains = self.validated.take()?;
        decode(&self.words).ok().map(|s| (s, gains))
    }

    /// Not inlined: a commit is rare, and inlined into the scan it made the hot path's
    /// code worse (measured: ~100 more instructions in the mean scan).
    #[inline(never)]
    fn commit(&mut self) -> Result<(), ErrorCode> {
        let crc = self.crc_expected.ok_or(ErrorCode::SettingsNotBegun)?;
        if self.received < SETTINGS_WORDS {
            return Err(ErrorCode::SettingsIncomplete);
        }
        self.crc_expected = None;
        self.received = 0;
        if self.crc_so_far != crc {
            return Err(ErrorCode::SettingsCrcMismatch);
        }
        // Checked where `decode` built it: moving a `Settings` out of its `Result` costs
        // three byte-wise copies of ~300 bytes on the target.
        let gains = match &decode(&self.words) {
            Ok(s) => s.validated_gains().map_err(ErrorCode::InvalidSetting)?,
            Err(e) => return Err(ErrorCode::InvalidSetting(*e)),
        };
        self.validated = Some(gains);
        Ok(())
    }
}

/// The messages that download `s`, as the SRC sends them: the begin, the chunks in index
/// order, the commit.
pub fn download_messages(s: &Settings) -> impl Iterator<Item = SettingsMessage> {
    let words = to_words(s);
    let crc = settings_crc(&words);
    let chunks = (0..SETTINGS_WORDS)
        .step_by(SETTINGS_CHUNK_WORDS)
        .map(move |first| {
            let mut chunk = heapless::Vec::new();
            for w in words.iter().skip(first).take(SETTINGS_CHUNK_WORDS) {
                // take() keeps it within the chunk's capacity
                let _ = chunk.push(*w);
            }
            SettingsMessage::Chunk {
                first_index: u16::try_from(first).unwrap_or(u16::MAX),
                words: chunk,
            }
        });
    core::iter::once(SettingsMessage::Begin { crc })
        .chain(chunks)
        .chain(core::iter::once(SettingsMessage::Commit))
}
