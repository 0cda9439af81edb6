//! Byte offsets and LSP positions: a line number and a column in UTF-16 code units.

use lsp_types::{Position, Range};

/// The starts of a text's lines, to convert byte offsets to positions and back.
#[derive(Clone, Debug)]
pub struct LineIndex<'t> {
    text: &'t str,
    starts: Vec<usize>,
}

impl<'t> LineIndex<'t> {
    /// Indexes `text`.
    pub fn new(text: &'t str) -> LineIndex<'t> {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        LineIndex { text, starts }
    }

    /// The position of byte `offset` (clamped to the text, and back to a character boundary).
    pub fn position(&self, offset: usize) -> Position {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let start = self.starts[line];
        let column: usize = self.text[start..offset].chars().map(char::len_utf16).sum();
        Position::new(line as u32, column as u32)
    }

    /// The range of bytes `start..end`.
    pub fn range(&self, start: usize, end: usize) -> Range {
        Range::new(self.position(start), self.position(end.max(start)))
    }

    /// The byte offset of `position`: a column past the end of its line is the line's end (before
    /// its line break), a line past the end is the end of the text, and a column inside a
    /// character's UTF-16 pair is that character's start.
    pub fn offset(&self, position: Position) -> usize {
        let Some(&start) = self.starts.get(position.line as usize) else {
            return self.text.len();
        };
        let end = self
            .starts
            .get(position.line as usize + 1)
            .map_or(self.text.len(), |&next| next - 1);
        let mut units = 0usize;
        for (i, c) in self.text[start..end].char_indices() {
            if units + c.len_utf16() > position.character as usize {
                return start + i;
            }
            units += c.len_utf16();
        }
        end
    }

    /// The range of the whole text.
    pub fn whole(&self) -> Range {
        Range::new(Position::new(0, 0), self.position(self.text.len()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_count_utf16_units() {
        // `é` is 2 bytes and 1 UTF-16 unit; `𝄞` is 4 bytes and 2 units.
        let text = "a = 1\nné𝄞x = 2\r\nlast";
        let ix = LineIndex::new(text);
        let x = text.find('x').unwrap();
        assert_eq!(ix.position(x), Position::new(1, 4));
        assert_eq!(ix.offset(Position::new(1, 4)), x);
        assert_eq!(ix.position(0), Position::new(0, 0));
        assert_eq!(ix.position(text.len()), Position::new(2, 4));
        // Inside the surrogate pair: the character's start.
        assert_eq!(ix.offset(Position::new(1, 3)), text.find('𝄞').unwrap());
        // Past the end of a line or of the text: clamped.
        assert_eq!(ix.offset(Position::new(0, 99)), 5);
        assert_eq!(ix.offset(Position::new(9, 0)), text.len());
        // A byte inside a character maps to the character's start.
        assert_eq!(
            ix.position(text.find('é').unwrap() + 1),
            Position::new(1, 1)
        );
    }

    #[test]
    fn round_trips_every_boundary() {
        let text = "ü\n\n€ x\n𝄞";
        let ix = LineIndex::new(text);
        for (i, _) in text.char_indices() {
            assert_eq!(ix.offset(ix.position(i)), i, "offset {i}");
        }
    }
}
