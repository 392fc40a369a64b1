//! The two hash functions the spaCy model's features depend on, bit for bit:
//! spaCy's string ids and thinc's `HashEmbed` row keys.

use super::symbols::SYMBOLS;

/// spaCy's string id (`StringStore.add`, `get_string_id`): 0 for "", the
/// reserved id of a spaCy symbol (e.g. "X" is 101), else the hash.
pub fn string_id(s: &str) -> u64 {
    if s.is_empty() {
        return 0;
    }
    match SYMBOLS.binary_search_by(|(k, _)| (*k).cmp(s)) {
        Ok(i) => SYMBOLS[i].1,
        Err(_) => hash_string(s),
    }
}

/// `spacy.strings.hash_string`: MurmurHash64A of the UTF-8 bytes with
/// seed 1 (`murmurhash.mrmr.hash64`).
pub fn hash_string(s: &str) -> u64 {
    murmur64a(s.as_bytes(), 1)
}

/// MurmurHash64A (Austin Appleby's 64-bit hash for 64-bit platforms), as the
/// `murmurhash` package that spaCy links compiles it (little-endian reads).
fn murmur64a(data: &[u8], seed: u64) -> u64 {
    const M: u64 = 0xc6a4_a793_5bd1_e995;
    const R: u32 = 47;
    let mut h = seed ^ (data.len() as u64).wrapping_mul(M);
    let mut chunks = data.chunks_exact(8);
    for chunk in &mut chunks {
        let mut k = u64::from_le_bytes(chunk.try_into().expect("8 bytes"));
        k = k.wrapping_mul(M);
        k ^= k >> R;
        k = k.wrapping_mul(M);
        h ^= k;
        h = h.wrapping_mul(M);
    }
    let tail = chunks.remainder();
    if !tail.is_empty() {
        for (i, &b) in tail.iter().enumerate() {
            h ^= u64::from(b) << (8 * i);
        }
        h = h.wrapping_mul(M);
    }
    h ^= h >> R;
    h = h.wrapping_mul(M);
    h ^= h >> R;
    h
}

/// thinc's `NumpyOps.hash` of one id: `MurmurHash3_x86_128_uint64` in
/// thinc/backends/numpy_ops.pyx, which despite its name is the x64 128-bit
/// finaliser applied to the one 8-byte block. Returns the four 32-bit words
/// whose rows `HashEmbed` sums.
pub fn row_keys(id: u64, seed: u32) -> [u32; 4] {
    let fmix = |mut k: u64| {
        k ^= k >> 33;
        k = k.wrapping_mul(0xff51_afd7_ed55_8ccd);
        k ^= k >> 33;
        k = k.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        k ^ (k >> 33)
    };
    let seed = u64::from(seed);
    let mut h1 = id.wrapping_mul(0x87c3_7b91_1142_53d5);
    h1 = h1.rotate_left(31);
    h1 = h1.wrapping_mul(0x4cf5_ad43_2745_937f);
    h1 ^= seed;
    h1 ^= 8;
    let mut h2 = seed ^ 8;
    h1 = h1.wrapping_add(h2);
    h2 = h2.wrapping_add(h1);
    h1 = fmix(h1);
    h2 = fmix(h2);
    h1 = h1.wrapping_add(h2);
    h2 = h2.wrapping_add(h1);
    [h1 as u32, (h1 >> 32) as u32, h2 as u32, (h2 >> 32) as u32]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values printed by spaCy 3.8 / thinc (`hash_string`, `NumpyOps().hash`).
    #[test]
    fn the_hashes_match_spacy_and_thinc() {
        assert_eq!(string_id("hello"), 5983625672228268878);
        assert_eq!(hash_string(""), 14313749767032693980);
        assert_eq!(string_id(""), 0);
        assert_eq!(string_id("X"), 101);
        assert!(
            SYMBOLS.windows(2).all(|w| w[0].0 < w[1].0),
            "sorted for the binary search"
        );
        assert_eq!(string_id("héllo"), 3824679941704047990);
        assert_eq!(
            row_keys(string_id("hello"), 8),
            [2726685510, 2083710382, 4090028265, 978081925]
        );
        assert_eq!(
            row_keys(1, 8),
            [1161550108, 2247783286, 1742325162, 1224191281]
        );
        assert_eq!(row_keys(0, 8), [0, 0, 0, 0]);
    }
}
