//! FNV-1a (64 bit) hashes for fingerprints: of a run's inputs (what `--resume` compares) and
//! of a model's mechanics (what `summary.json` records). Not a cryptographic hash: it tells
//! inputs apart, it does not resist forgery.

/// An FNV-1a 64 hash being built.
#[derive(Debug, Clone)]
pub(crate) struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// The hash of `parts`, as 16 hex digits.
    pub(crate) fn of(parts: &[&[u8]]) -> String {
        let mut h = Fnv::default();
        for p in parts {
            h.add(p);
        }
        h.hex()
    }

    /// The hash so far, as 16 hex digits.
    pub(crate) fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }

    /// Add one part.
    pub(crate) fn add(&mut self, bytes: &[u8]) {
        // Length first, so that concatenations of different parts cannot collide trivially.
        for b in (bytes.len() as u64).to_le_bytes().iter().chain(bytes) {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Add the bit patterns of `values` as one part.
    pub(crate) fn add_f64s(&mut self, values: impl IntoIterator<Item = f64>) {
        let bytes: Vec<u8> = values
            .into_iter()
            .flat_map(|v| v.to_bits().to_le_bytes())
            .collect();
        self.add(&bytes);
    }

    /// Add `values` as one part (each as 8 little-endian bytes).
    pub(crate) fn add_usizes(&mut self, values: impl IntoIterator<Item = usize>) {
        let bytes: Vec<u8> = values
            .into_iter()
            .flat_map(|v| (v as u64).to_le_bytes())
            .collect();
        self.add(&bytes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_length_prefixed() {
        // "ab" + "c" and "a" + "bc" are the same bytes in other parts: different hashes.
        assert_ne!(Fnv::of(&[b"ab", b"c"]), Fnv::of(&[b"a", b"bc"]));
        assert_eq!(Fnv::of(&[b"ab", b"c"]), Fnv::of(&[b"ab", b"c"]));
        assert_eq!(Fnv::of(&[]).len(), 16);
    }
}
