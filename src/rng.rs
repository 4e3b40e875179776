//! Seeded random streams: one per purpose and per agent, keyed by the stable agent id
//! (never by `Entity` bits or iteration order), so adding a consumer never shifts another.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream is used for; part of the stream number.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Purpose {
    RangeNoise = 1,
    RadioLoss = 2,
    ReplyLoss = 3,
}

/// The stream of `purpose` for agent `agent_id` under scenario `seed`.
pub fn stream(seed: u64, agent_id: u32, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((u64::from(agent_id) << 8) | purpose as u64);
    rng
}
