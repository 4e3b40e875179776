//! Seeded random streams: one per purpose, per agent and per tick, keyed by the stable agent
//! id (never by `Entity` bits or iteration order). A draw for agent `a` at tick `k` comes from
//! ChaCha8 stream `(a, purpose)` at word position `k · 2^24`, so it depends on nothing else:
//! adding a consumer, skipping a draw, or changing a probability never shifts another draw, and
//! no agent stores a generator.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream is used for; part of the stream number.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Purpose {
    RangeNoise = 1,
    RadioLoss = 2,
    ReplyLoss = 3,
    /// Gilbert–Elliott state transitions of a receiver's link.
    BurstState = 4,
    /// Extra delay of a message, by its send tick.
    Jitter = 5,
    /// A leadership handover's messages (`mode::handover`), by the tick each was sent: the
    /// offer and the go to the candidate, its acknowledgement and its first broadcasts as
    /// leader to the old leader.
    HandoverOffer = 6,
    HandoverAck = 7,
    HandoverGo = 8,
    HandoverHeard = 9,
}

/// Words of randomness reserved for one agent, purpose and tick (2^24 = 16 M).
const WORDS_PER_TICK: u128 = 1 << 24;

/// The stream of `purpose` for agent `agent_id` under scenario `seed`, from its start.
pub fn stream(seed: u64, agent_id: u32, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((u64::from(agent_id) << 8) | purpose as u64);
    rng
}

/// The draws of `purpose` for agent `agent_id` during tick `tick`.
pub fn stream_at(seed: u64, agent_id: u32, purpose: Purpose, tick: u64) -> ChaCha8Rng {
    let mut rng = stream(seed, agent_id, purpose);
    rng.set_word_pos(u128::from(tick) * WORDS_PER_TICK);
    rng
}

/// [`stream_at`], made on its first draw: making one costs a ChaCha block (about 300
/// instructions), which a scan with nothing in range, that draws no noise, never needs. Its
/// draws are those of the stream itself.
pub struct LazyStream {
    key: (u64, u32, Purpose, u64),
    rng: Option<ChaCha8Rng>,
}

impl LazyStream {
    pub fn new(seed: u64, agent_id: u32, purpose: Purpose, tick: u64) -> Self {
        Self { key: (seed, agent_id, purpose, tick), rng: None }
    }

    fn rng(&mut self) -> &mut ChaCha8Rng {
        let (seed, agent_id, purpose, tick) = self.key;
        self.rng.get_or_insert_with(|| stream_at(seed, agent_id, purpose, tick))
    }
}

impl rand::TryRng for LazyStream {
    type Error = std::convert::Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Self::Error> {
        self.rng().try_next_u32()
    }

    fn try_next_u64(&mut self) -> Result<u64, Self::Error> {
        self.rng().try_next_u64()
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Self::Error> {
        self.rng().try_fill_bytes(dst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn a_lazy_stream_draws_what_its_stream_draws() {
        let (mut lazy, mut eager) = (LazyStream::new(7, 3, Purpose::RangeNoise, 10), stream_at(7, 3, Purpose::RangeNoise, 10));
        for _ in 0..100 {
            assert_eq!(lazy.next_u32(), eager.next_u32());
            assert_eq!(lazy.next_u64(), eager.next_u64());
        }
        let (mut a, mut b) = ([0u8; 37], [0u8; 37]);
        lazy.fill_bytes(&mut a);
        eager.fill_bytes(&mut b);
        assert_eq!(a, b);
        // Made only when drawn from.
        assert!(LazyStream::new(7, 3, Purpose::RangeNoise, 10).rng.is_none());
    }

    #[test]
    fn streams_differ_by_agent_purpose_and_tick_and_repeat_exactly() {
        let a = stream_at(7, 3, Purpose::RadioLoss, 10).next_u64();
        assert_eq!(a, stream_at(7, 3, Purpose::RadioLoss, 10).next_u64());
        assert_ne!(a, stream_at(7, 4, Purpose::RadioLoss, 10).next_u64());
        assert_ne!(a, stream_at(7, 3, Purpose::ReplyLoss, 10).next_u64());
        assert_ne!(a, stream_at(7, 3, Purpose::RadioLoss, 11).next_u64());
        assert_ne!(a, stream_at(8, 3, Purpose::RadioLoss, 10).next_u64());
    }
}
