//! Maps keyed by exact bit patterns (a design's variables, a boundary parameter): a
//! multiply-rotate mix of each 64-bit word (as rustc's FxHash) is all such keys need;
//! SipHash's resistance to chosen keys buys nothing here and cost a third of a memo's answer.

use std::collections::HashMap;

/// The hasher of [`BitsMap`].
#[derive(Clone, Copy, Default)]
pub struct BitsHasher(u64);

impl std::hash::Hasher for BitsHasher {
    fn finish(&self) -> u64 {
        // (the product's high bits folded into the low ones, which pick the bucket)
        self.0 ^ (self.0 >> 32)
    }
    fn write(&mut self, bytes: &[u8]) {
        for c in bytes.chunks(8) {
            let mut w = [0u8; 8];
            w[..c.len()].copy_from_slice(c);
            self.write_u64(u64::from_le_bytes(w));
        }
    }
    fn write_u64(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, w: usize) {
        self.write_u64(w as u64);
    }
}

/// A map keyed by bit patterns.
pub type BitsMap<K, V> = HashMap<K, V, std::hash::BuildHasherDefault<BitsHasher>>;
