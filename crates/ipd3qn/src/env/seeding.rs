//! Gymnasium's seeding, reproduced outside Python: `reset(seed=s)` builds
//! `np.random.Generator(np.random.PCG64(np.random.SeedSequence(s)))`. [`NumpyPcg64::from_seed`]
//! is that generator, bit for bit, so `trace --seed` gives Gymnasium's initial states. The
//! training runs use the project's own generator (ChaCha); this is for parity only.

use rand::RngCore;

const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;
const POOL_SIZE: usize = 4;
const PCG_MULTIPLIER: u128 = (2_549_297_995_355_413_924u128 << 64) | 4_865_540_595_714_422_341u128;

/// numpy's `SeedSequence(entropy).generate_state(4, np.uint64)` for an integer entropy.
pub fn seed_sequence_state(entropy: u128) -> [u64; 4] {
    // The integer split into little-endian u32 words; 0 is the one word [0].
    let mut words = Vec::new();
    let mut e = entropy;
    loop {
        words.push(e as u32);
        e >>= 32;
        if e == 0 {
            break;
        }
    }
    let mut hash_const = INIT_A;
    let mut hashmix = |value: u32| {
        let mut v = value ^ hash_const;
        hash_const = hash_const.wrapping_mul(MULT_A);
        v = v.wrapping_mul(hash_const);
        v ^ (v >> XSHIFT)
    };
    let mix = |x: u32, y: u32| {
        let r = MIX_MULT_L.wrapping_mul(x).wrapping_sub(MIX_MULT_R.wrapping_mul(y));
        r ^ (r >> XSHIFT)
    };
    let mut pool = [0u32; POOL_SIZE];
    for (i, slot) in pool.iter_mut().enumerate() {
        *slot = hashmix(words.get(i).copied().unwrap_or(0));
    }
    for src in 0..POOL_SIZE {
        for dst in 0..POOL_SIZE {
            if src != dst {
                let h = hashmix(pool[src]);
                pool[dst] = mix(pool[dst], h);
            }
        }
    }
    for &word in words.iter().skip(POOL_SIZE) {
        for dst in 0..POOL_SIZE {
            let h = hashmix(word);
            pool[dst] = mix(pool[dst], h);
        }
    }
    let mut hash_const = INIT_B;
    let mut out = [0u32; 8];
    for (i, slot) in out.iter_mut().enumerate() {
        let mut v = pool[i % POOL_SIZE] ^ hash_const;
        hash_const = hash_const.wrapping_mul(MULT_B);
        v = v.wrapping_mul(hash_const);
        *slot = v ^ (v >> XSHIFT);
    }
    std::array::from_fn(|k| u64::from(out[2 * k]) | (u64::from(out[2 * k + 1]) << 32))
}

/// numpy's `PCG64` bit generator (PCG XSL-RR 128/64).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NumpyPcg64 {
    pub state: u128,
    pub inc: u128,
}

impl NumpyPcg64 {
    /// `PCG64(SeedSequence(seed))`, which is what Gymnasium's `reset(seed=seed)` uses.
    pub fn from_seed(seed: u128) -> Self {
        let s = seed_sequence_state(seed);
        let initstate = (u128::from(s[0]) << 64) | u128::from(s[1]);
        let initseq = (u128::from(s[2]) << 64) | u128::from(s[3]);
        let mut rng = NumpyPcg64 {
            state: 0,
            inc: (initseq << 1) | 1,
        };
        rng.advance();
        rng.state = rng.state.wrapping_add(initstate);
        rng.advance();
        rng
    }

    fn advance(&mut self) {
        self.state = self.state.wrapping_mul(PCG_MULTIPLIER).wrapping_add(self.inc);
    }
}

impl RngCore for NumpyPcg64 {
    fn next_u32(&mut self) -> u32 {
        // numpy buffers the upper half for the next call; no env here asks for u32s.
        self.next_u64() as u32
    }

    fn next_u64(&mut self) -> u64 {
        self.advance();
        let rot = (self.state >> 122) as u32;
        (((self.state >> 64) as u64) ^ (self.state as u64)).rotate_right(rot)
    }

    fn fill_bytes(&mut self, dst: &mut [u8]) {
        for chunk in dst.chunks_mut(8) {
            let v = self.next_u64().to_le_bytes();
            chunk.copy_from_slice(&v[..chunk.len()]);
        }
    }
}
