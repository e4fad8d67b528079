//! The framing of fe2dem's binary files (`.pack` cells, `checkpoint.bin`):
//! a magic, a format version, the payload's uncompressed length, a checksum,
//! then the zstd-compressed payload (see `docs` in README, "File formats").
//!
//! ```text
//! bytes 0..8    magic, e.g. `FE2DEMPK`
//! bytes 8..12   format version, u32 little-endian
//! bytes 12..20  uncompressed payload length n, u64 LE
//! bytes 20..28  checksum, u64 LE: XXH3-64 of bytes 8..20 followed by the body
//! bytes 28..    body: zstd(payload), payload = n bytes
//! ```
//!
//! Reading checks, in this order and before anything large is allocated:
//! the magic, the version, the checksum (over the compressed body, so a
//! flipped bit anywhere after the magic is caught before decompression), the
//! declared length against the caller's cap, and finally that the body
//! inflates to exactly n bytes (decompression stops at n + 1).
//!
//! Version-1 files (magic, version, body; no length, no checksum) are still
//! read, decompressed up to the cap, and reported as unchecked.

use std::io::Read;
use xxhash_rust::xxh3::Xxh3;

/// Length of the header of a checksummed frame.
pub const HEADER_LEN: usize = 28;

/// The frame version that has neither length nor checksum.
pub const LEGACY_VERSION: u32 = 1;

/// What a reader accepts.
#[derive(Debug, Clone, Copy)]
pub struct FrameSpec {
    /// The magic bytes.
    pub magic: &'static [u8; 8],
    /// The current (checksummed) version written.
    pub version: u32,
    /// What the file is, for messages ("fe2dem .pack file").
    pub what: &'static str,
}

/// A decoded frame.
#[derive(Debug)]
pub struct Decoded {
    /// The uncompressed payload.
    pub payload: Vec<u8>,
    /// The file's version.
    pub version: u32,
    /// False for a legacy file, read without a checksum.
    pub checked: bool,
}

fn checksum(meta: &[u8], body: &[u8]) -> u64 {
    let mut h = Xxh3::new();
    h.update(meta);
    h.update(body);
    h.digest()
}

/// Frames `payload`: header, then zstd at `level`.
pub fn encode(spec: &FrameSpec, payload: &[u8], level: i32) -> Vec<u8> {
    let body = zstd::encode_all(payload, level).expect("compressing into memory cannot fail");
    let mut out = Vec::with_capacity(HEADER_LEN + body.len());
    out.extend_from_slice(spec.magic);
    out.extend_from_slice(&spec.version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    let sum = checksum(&out[8..20], &body);
    out.extend_from_slice(&sum.to_le_bytes());
    out.extend_from_slice(&body);
    out
}

/// Human-readable byte count.
pub fn bytes_text(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "kB", "MB", "GB", "TB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < UNITS.len() {
        v /= 1000.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Inflates `body`, failing past `limit` bytes.
fn inflate(body: &[u8], limit: u64) -> Result<Vec<u8>, String> {
    let dec = zstd::stream::read::Decoder::new(body)
        .map_err(|e| format!("corrupt compressed data: {e}"))?;
    let mut out = Vec::new();
    dec.take(limit.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| format!("corrupt compressed data: {e}"))?;
    Ok(out)
}

/// Reads a frame; `cap` bounds the uncompressed payload (bytes). The error
/// is a reason in plain words, without the file's name.
pub fn decode(spec: &FrameSpec, bytes: &[u8], cap: u64) -> Result<Decoded, String> {
    decode_accepting(spec, &[], bytes, cap)
}

/// [`decode`], also accepting the earlier checksummed versions `older`
/// (the caller reads their payloads by [`Decoded::version`]).
pub fn decode_accepting(
    spec: &FrameSpec,
    older: &[u32],
    bytes: &[u8],
    cap: u64,
) -> Result<Decoded, String> {
    if bytes.len() < 12 || &bytes[..8] != spec.magic {
        return Err(format!("not an {} (bad magic bytes)", spec.what));
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version == LEGACY_VERSION && spec.version != LEGACY_VERSION {
        let payload = inflate(&bytes[12..], cap)?;
        if payload.len() as u64 > cap {
            return Err(format!(
                "the compressed data inflates past the limit of {} (a corrupt or hostile file)",
                bytes_text(cap)
            ));
        }
        return Ok(Decoded {
            payload,
            version,
            checked: false,
        });
    }
    if version != spec.version && !older.contains(&version) {
        let mut read: Vec<String> = std::iter::once(LEGACY_VERSION)
            .chain(older.iter().copied())
            .chain(std::iter::once(spec.version))
            .map(|v| v.to_string())
            .collect();
        let last = read.pop().unwrap_or_default();
        return Err(format!(
            "unsupported version {version} (this build reads versions {} and {last})",
            read.join(", ")
        ));
    }
    if bytes.len() < HEADER_LEN {
        return Err(format!(
            "truncated: {} bytes, shorter than the {HEADER_LEN}-byte header",
            bytes.len()
        ));
    }
    let n = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let stored = u64::from_le_bytes(bytes[20..28].try_into().expect("8 bytes"));
    let body = &bytes[HEADER_LEN..];
    if checksum(&bytes[8..20], body) != stored {
        return Err(
            "checksum mismatch: the file is damaged (truncated or altered) and is not used".into(),
        );
    }
    if n > cap {
        return Err(format!(
            "declares {} of uncompressed data, above the limit of {}",
            bytes_text(n),
            bytes_text(cap)
        ));
    }
    let payload = inflate(body, n)?;
    if payload.len() as u64 != n {
        return Err(format!(
            "the compressed data inflates to {} bytes, not the {n} declared",
            if payload.len() as u64 > n {
                format!("more than {n}")
            } else {
                payload.len().to_string()
            }
        ));
    }
    Ok(Decoded {
        payload,
        version,
        checked: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: FrameSpec = FrameSpec {
        magic: b"TESTMAGI",
        version: 2,
        what: "test file",
    };

    #[test]
    fn round_trip_and_every_single_bit_flip_is_caught() {
        let payload: Vec<u8> = (0..2000u32).map(|i| (i * 7 % 251) as u8).collect();
        let bytes = encode(&SPEC, &payload, 3);
        let d = decode(&SPEC, &bytes, 1 << 20).unwrap();
        assert_eq!(d.payload, payload);
        assert!(d.checked);
        for bit in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[bit / 8] ^= 1 << (bit % 8);
            assert!(decode(&SPEC, &b, 1 << 20).is_err(), "bit {bit} not caught");
        }
    }

    #[test]
    fn a_declared_length_above_the_cap_is_refused_before_inflating() {
        let payload = vec![0u8; 1 << 20];
        let bytes = encode(&SPEC, &payload, 3);
        let e = decode(&SPEC, &bytes, 1000).unwrap_err();
        assert!(e.contains("above the limit"), "{e}");
    }

    #[test]
    fn a_legacy_bomb_stops_at_the_cap() {
        let body = zstd::encode_all(&vec![0u8; 1 << 22][..], 19).unwrap();
        let mut bytes = SPEC.magic.to_vec();
        bytes.extend_from_slice(&1u32.to_le_bytes());
        bytes.extend_from_slice(&body);
        let e = decode(&SPEC, &bytes, 1 << 16).unwrap_err();
        assert!(e.contains("limit"), "{e}");
        let d = decode(&SPEC, &bytes, 1 << 23).unwrap();
        assert!(!d.checked);
        assert_eq!(d.payload.len(), 1 << 22);
    }
}
