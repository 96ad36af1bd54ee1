//! LZF decompression (Marc Lehmann's liblzf format), the compression of PCD's
//! `binary_compressed` bodies.
//!
//! Written here rather than taken from the `lzf` crate, which is deprecated. The stream is a
//! sequence of runs, each starting with a control byte `ctrl`:
//! - `ctrl < 32`: a literal run, the next `ctrl + 1` bytes copied as they are;
//! - otherwise a back reference: length `ctrl >> 5` (7 meaning "7 plus the next byte"), plus 2;
//!   distance `((ctrl & 31) << 8) + next byte + 1` back from the end of the output so far. The
//!   copy may overlap what it produces (a run of one repeated byte).
//!
//! Every read and every copy is bounds-checked: a corrupt stream is an [`LzfError`], never a
//! panic or a read outside the input, and the output is exactly the declared size or an error.

/// The longest output a back reference of three input bytes makes (`7 + 255 + 2`): with the
/// shortest literal run (two bytes for one), no stream expands more than this many times, so a
/// declared size beyond it is refused before anything is allocated.
const MAX_EXPANSION: u64 = 264 / 3 + 1;

/// Why an LZF stream could not be decompressed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LzfError {
    /// The declared output size cannot come from a stream this short.
    #[error("declared {declared} bytes of output from {input} compressed bytes, more than LZF can expand to")]
    ImpossibleSize {
        /// Declared output size, bytes.
        declared: u64,
        /// Compressed input size, bytes.
        input: usize,
    },
    /// A literal run or a back reference goes past the end of the input.
    #[error("the stream ends inside the run starting at compressed byte {at}")]
    InputTruncated {
        /// Offset of the run's control byte in the input.
        at: usize,
    },
    /// A back reference points before the start of the output.
    #[error("the back reference at compressed byte {at} reaches {distance} bytes back, only {produced} bytes have been produced")]
    BadReference {
        /// Offset of the control byte in the input.
        at: usize,
        /// How far back it reaches, bytes.
        distance: usize,
        /// Output so far, bytes.
        produced: usize,
    },
    /// The stream produces more than the declared size.
    #[error("the run at compressed byte {at} overflows the declared {declared} bytes of output")]
    Overflow {
        /// Offset of the run's control byte in the input.
        at: usize,
        /// Declared output size, bytes.
        declared: usize,
    },
    /// The stream ends before producing the declared size.
    #[error("the stream produced {produced} bytes, {declared} were declared")]
    ShortOutput {
        /// Output produced, bytes.
        produced: usize,
        /// Declared output size, bytes.
        declared: usize,
    },
}

/// Decompresses `input` into exactly `declared` bytes.
pub fn decompress(input: &[u8], declared: usize) -> Result<Vec<u8>, LzfError> {
    let bound = (input.len() as u64).saturating_mul(MAX_EXPANSION);
    if declared as u64 > bound {
        return Err(LzfError::ImpossibleSize { declared: declared as u64, input: input.len() });
    }
    let mut out: Vec<u8> = Vec::with_capacity(declared);
    let mut ip = 0;
    while ip < input.len() {
        let at = ip;
        let ctrl = usize::from(input[ip]);
        ip += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            let run = input.get(ip..ip + len).ok_or(LzfError::InputTruncated { at })?;
            if out.len() + len > declared {
                return Err(LzfError::Overflow { at, declared });
            }
            out.extend_from_slice(run);
            ip += len;
            continue;
        }
        let mut len = ctrl >> 5;
        if len == 7 {
            len += usize::from(*input.get(ip).ok_or(LzfError::InputTruncated { at })?);
            ip += 1;
        }
        len += 2;
        let low = usize::from(*input.get(ip).ok_or(LzfError::InputTruncated { at })?);
        ip += 1;
        let distance = ((ctrl & 0x1f) << 8) + low + 1;
        let produced = out.len();
        if distance > produced {
            return Err(LzfError::BadReference { at, distance, produced });
        }
        if produced + len > declared {
            return Err(LzfError::Overflow { at, declared });
        }
        let start = produced - distance;
        if distance >= len {
            out.extend_from_within(start..start + len);
        } else {
            // Overlapping copy: each byte may be one this reference has just written.
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
    }
    if out.len() != declared {
        return Err(LzfError::ShortOutput { produced: out.len(), declared });
    }
    Ok(out)
}

/// A simple LZF compressor for the tests (greedy, a hash of three bytes): streams liblzf and
/// PCL would also decode.
#[cfg(test)]
pub(crate) fn compress(data: &[u8]) -> Vec<u8> {
    const MAX_LITERAL: usize = 32;
    const MAX_DISTANCE: usize = 1 << 13;
    const MAX_REF: usize = 264;
    let mut out = Vec::new();
    let mut table = vec![usize::MAX; 1 << 14];
    let mut literal: Vec<u8> = Vec::new();
    let flush = |out: &mut Vec<u8>, literal: &mut Vec<u8>| {
        for chunk in literal.chunks(MAX_LITERAL) {
            out.push((chunk.len() - 1) as u8);
            out.extend_from_slice(chunk);
        }
        literal.clear();
    };
    let mut i = 0;
    while i < data.len() {
        if i + 3 <= data.len() {
            let key = (usize::from(data[i]) << 8) ^ (usize::from(data[i + 1]) << 4) ^ usize::from(data[i + 2]);
            let h = ((key * 2_654_435_761) >> 18) & 0x3fff;
            let cand = table[h];
            table[h] = i;
            if cand != usize::MAX && i - cand <= MAX_DISTANCE && data[cand..cand + 3] == data[i..i + 3] {
                let mut len = 3;
                while len < MAX_REF && i + len < data.len() && data[cand + len] == data[i + len] {
                    len += 1;
                }
                flush(&mut out, &mut literal);
                let (l, d) = (len - 2, i - cand - 1);
                if l < 7 {
                    out.push(((l << 5) | (d >> 8)) as u8);
                } else {
                    out.push(((7 << 5) | (d >> 8)) as u8);
                    out.push((l - 7) as u8);
                }
                out.push((d & 0xff) as u8);
                i += len;
                continue;
            }
        }
        literal.push(data[i]);
        i += 1;
    }
    flush(&mut out, &mut literal);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn decodes_a_hand_made_stream_with_an_overlapping_reference() {
        // "ab" literally, then a reference 2 back, length 6: "ababab"; then 'c'.
        let stream = [1, b'a', b'b', (4 << 5), 1, 0, b'c'];
        assert_eq!(decompress(&stream, 9).unwrap(), b"ababababc");
    }

    #[test]
    fn long_reference_uses_the_extra_length_byte() {
        // One 'z', then a reference 1 back of length 7 + 100 + 2 = 109.
        let stream = [0, b'z', 7 << 5, 100, 0];
        assert_eq!(decompress(&stream, 110).unwrap(), vec![b'z'; 110]);
    }

    #[test]
    fn corrupt_streams_are_the_specific_errors() {
        assert_eq!(decompress(&[5, 1, 2], 6), Err(LzfError::InputTruncated { at: 0 }));
        assert_eq!(decompress(&[0, 1, 7 << 5], 20), Err(LzfError::InputTruncated { at: 2 }));
        assert_eq!(decompress(&[0, 1, 1 << 5, 4], 4), Err(LzfError::BadReference { at: 2, distance: 5, produced: 1 }));
        assert_eq!(decompress(&[2, 1, 2, 3], 2), Err(LzfError::Overflow { at: 0, declared: 2 }));
        assert_eq!(decompress(&[2, 1, 2, 3], 4), Err(LzfError::ShortOutput { produced: 3, declared: 4 }));
        assert!(matches!(decompress(&[0, 1], 1 << 30), Err(LzfError::ImpossibleSize { .. })));
        assert_eq!(decompress(&[], 0), Ok(vec![]));
    }

    #[test]
    fn the_expansion_bound_admits_the_densest_stream() {
        let data = vec![7u8; 100_000];
        let c = compress(&data);
        assert!(data.len() as u64 > c.len() as u64 * 80, "{} -> {}", data.len(), c.len());
        assert_eq!(decompress(&c, data.len()).unwrap(), data);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

        #[test]
        fn compress_then_decompress_is_the_identity(data in proptest::collection::vec(prop_oneof![Just(0u8), Just(1u8), any::<u8>()], 0..4000)) {
            let c = compress(&data);
            prop_assert_eq!(decompress(&c, data.len()).unwrap(), data);
        }

        #[test]
        fn corrupting_a_stream_never_panics(
            data in proptest::collection::vec(0u8..4, 1..2000),
            flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
            cut in any::<prop::sample::Index>(),
        ) {
            let mut c = compress(&data);
            for (at, v) in flips {
                let k = at.index(c.len());
                c[k] = v;
            }
            c.truncate(cut.index(c.len() + 1));
            if let Ok(out) = decompress(&c, data.len()) {
                prop_assert_eq!(out.len(), data.len());
            }
        }
    }
}
