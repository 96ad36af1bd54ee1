//! Fixed-capacity, NUL-terminated UTF-8 text fields (process and channel names in samples).

/// Writes `s` into `dst`, truncated at a character boundary so that a NUL always fits.
/// Returns false when `s` had to be truncated.
pub fn set(dst: &mut [u8], s: &str) -> bool {
    dst.fill(0);
    let cap = dst.len().saturating_sub(1);
    let mut n = s.len().min(cap);
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    dst[..n].copy_from_slice(&s.as_bytes()[..n]);
    n == s.len()
}

/// Reads the text in `src`: the bytes before the first NUL, if they are UTF-8 and a NUL exists.
pub fn as_str(src: &[u8]) -> Option<&str> {
    let end = src.iter().position(|&b| b == 0)?;
    core::str::from_utf8(&src[..end]).ok()
}

#[cfg(test)]
mod tests {
    #[test]
    fn text_round_trips_and_truncates_on_a_char_boundary() {
        let mut buf = [0u8; 8];
        assert!(super::set(&mut buf, "abc"));
        assert_eq!(super::as_str(&buf), Some("abc"));
        assert!(!super::set(&mut buf, "ééééé"));
        assert_eq!(super::as_str(&buf), Some("ééé"));
        assert_eq!(super::as_str(&[b'a'; 4]), None);
    }
}
