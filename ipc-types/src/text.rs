//! Text in fixed-size fields: UTF-8, zero-padded. Frames carry names and messages this
//! way because a `Pod` frame cannot hold a `String`.

/// Writes `text` into `field`, zero-padded; a text too long is cut at the last
/// character boundary that fits.
pub fn write_text(field: &mut [u8], text: &str) {
    let mut end = text.len().min(field.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    field.fill(0);
    field[..end].copy_from_slice(&text.as_bytes()[..end]);
}

/// The text in `field`: up to the first zero byte, and up to the first byte that is
/// not UTF-8 if a writer put one there.
pub fn read_text(field: &[u8]) -> &str {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    match std::str::from_utf8(&field[..end]) {
        Ok(text) => text,
        Err(error) => std::str::from_utf8(&field[..error.valid_up_to()]).unwrap_or_default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_and_is_cut_at_a_character() {
        let mut field = [0xffu8; 8];
        write_text(&mut field, "RoboFEI");
        assert_eq!(read_text(&field), "RoboFEI");
        write_text(&mut field, "ER-Force!");
        assert_eq!(read_text(&field), "ER-Force");
        // "é" is two bytes; the cut never splits it.
        write_text(&mut field, "TIGERs é");
        assert_eq!(read_text(&field), "TIGERs ");
        write_text(&mut field, "");
        assert_eq!(read_text(&field), "");
        assert_eq!(read_text(&[b'a', 0xff, b'b']), "a");
    }
}
