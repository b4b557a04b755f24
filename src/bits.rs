//! Maps keyed by exact bit patterns (a design's variables, a boundary parameter): a
//! multiply-rotate mix of each 64-bit word (as rustc's FxHash) and a final avalanche
//! (splitmix64's), so that every bit of a key reaches the bucket index (the rim parameters,
//! integers over 120 2^m, differ mostly in their high bits); SipHash's resistance to chosen
//! keys buys nothing here and cost a third of a memo's answer.

use std::collections::HashMap;

/// The hasher of [`BitsMap`].
#[derive(Clone, Copy, Default)]
pub struct BitsHasher(u64);

impl std::hash::Hasher for BitsHasher {
    fn finish(&self) -> u64 {
        // every bit into the low ones, which pick the bucket (splitmix64's finaliser)
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn write(&mut self, bytes: &[u8]) {
        // (a key of u64 words arrives here as its bytes: whole words are read as such, the
        // same words a byte-by-byte copy gives, without a copy call per word)
        let mut words = bytes.chunks_exact(8);
        for c in &mut words {
            self.write_u64(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        let rest = words.remainder();
        if !rest.is_empty() {
            let mut w = [0u8; 8];
            w[..rest.len()].copy_from_slice(rest);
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::hash::{BuildHasher, BuildHasherDefault};

    /// Self-consistency: bytes hash as the words they make, little-endian, the last one
    /// padded with zeros (what the byte-by-byte copy did before the whole-word path), for
    /// every length up to three words and a bit.
    #[test]
    fn bytes_hash_as_their_padded_words() {
        let bytes: Vec<u8> = (0u8..27)
            .map(|b| b.wrapping_mul(37).wrapping_add(11))
            .collect();
        for n in 0..=bytes.len() {
            let mut h = BitsHasher::default();
            std::hash::Hasher::write(&mut h, &bytes[..n]);
            let mut g = BitsHasher::default();
            for c in bytes[..n].chunks(8) {
                let mut w = [0u8; 8];
                w[..c.len()].copy_from_slice(c);
                std::hash::Hasher::write_u64(&mut g, u64::from_le_bytes(w));
            }
            assert_eq!(
                std::hash::Hasher::finish(&h),
                std::hash::Hasher::finish(&g),
                "{n} bytes"
            );
        }
    }

    /// Rim parameters k / (120 2^m), as the clearance search polls them, spread over the
    /// buckets of a 2048-bucket table about as random hashes would (n keys in b buckets at
    /// random fill b (1 - exp(-n / b)) of them on average, a handful at most in one): every
    /// bit of a key counts.
    #[test]
    fn boundary_parameters_spread_over_the_buckets() {
        let b = BuildHasherDefault::<BitsHasher>::default();
        let mut keys = Vec::new();
        for m in 0..13u32 {
            for k in 0..120u64 {
                let t = k as f64 / (120.0 * f64::from(1u32 << m)) + 0.25;
                keys.push(t.to_bits());
            }
        }
        keys.sort_unstable();
        keys.dedup();
        let n = keys.len();
        assert!(n > 500, "{n} distinct keys");
        let mut count = vec![0usize; 2048];
        for k in &keys {
            count[(b.hash_one(k) as usize) & 2047] += 1;
        }
        let used = count.iter().filter(|&&c| c > 0).count();
        let most = *count.iter().max().unwrap();
        let expected = 2048.0 * (1.0 - (-(n as f64) / 2048.0).exp());
        assert!(
            used as f64 > 0.9 * expected && most <= 8,
            "{n} keys: {used} buckets used (random: {expected:.0}), {most} at most in one"
        );
    }
}
