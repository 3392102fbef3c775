//! Matching replies to requests.
//!
//! A Tinymovr answers a read (an RTR frame) with a data frame on the same
//! id and nothing else: no sequence number. So which request a reply
//! answers is a bet, and the bet must recover from every way a frame goes
//! astray:
//!
//! - A late reply (the driver stalled longer than the reply timeout, and
//!   the host asked again) is followed by the answer to the second
//!   request. Taken as the answer to the next round's read, it would make
//!   every later measurement one round old.
//! - A lost reply or a lost request leaves a request that is never
//!   answered. Paired in order, every later reply would answer the request
//!   before it: one lost frame shifted the pairing for good (each round
//!   then dropped its own answer as stale and waited a whole reply timeout
//!   to ask again; found by the red team of stop 16).
//!
//! The rule: one request per id is waiting at a time. Asking again
//! replaces the request it repeats (its answer, if it still comes, is the
//! first after the re-request, and the driver answers in order), so the
//! first reply after the latest request on an id is its answer, and any
//! further reply on that id is dropped, with no request to answer. Before
//! a round sends its requests, the host drains what has arrived since the
//! last round ([`crate::driver`]): a frame that came before a request was
//! sent cannot be its answer, even if the host reads it only after.

/// What a received reply is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// The answer to a request of this round.
    Current,
    /// The answer to a request of an earlier round, still waiting (a
    /// round that ended before all its replies came).
    Stale,
    /// No request of ours is waiting on that id (the second answer after
    /// a re-request, a copy, another host's read).
    Unsolicited,
}

#[derive(Debug, Default)]
pub struct Rounds {
    round: u64,
    /// (id, round) of the request waiting on each id: one per id.
    waiting: Vec<(u32, u64)>,
    pub stale: u64,
    pub unsolicited: u64,
    /// Requests of the round on its ids (ours, and other hosts' seen on
    /// the bus), and the data frames on them, the ones read in the next
    /// round's drain included: more answers than requests, round after
    /// round, is two devices answering on one id.
    requests: u64,
    answers: u64,
    /// Re-requests in this round and the last: a late duplicate of one
    /// may land a round later, and is no extra answer.
    re_requests: u64,
    re_requested_last: bool,
}

impl Rounds {
    pub fn new() -> Rounds {
        Rounds {
            waiting: Vec::with_capacity(16),
            ..Rounds::default()
        }
    }

    /// Starts a round of reads; says whether the last one got more
    /// answers than it had requests.
    pub fn next_round(&mut self) -> bool {
        let extra =
            self.answers > self.requests && self.re_requests == 0 && !self.re_requested_last;
        self.re_requested_last = self.re_requests > 0;
        self.round += 1;
        self.requests = 0;
        self.answers = 0;
        self.re_requests = 0;
        extra
    }

    /// A read of `id` was sent: it replaces any request waiting on `id`.
    pub fn sent(&mut self, id: u32) {
        self.requests += 1;
        if self.waiting.iter().any(|&(i, _)| i == id) {
            self.re_requests += 1;
        }
        self.waiting.retain(|&(i, _)| i != id);
        self.waiting.push((id, self.round));
    }

    /// Another host's read of `id` was seen: its answer is no extra one.
    pub fn foreign_request(&mut self) {
        self.requests += 1;
    }

    /// A data frame on `id` arrived.
    pub fn received(&mut self, id: u32) -> Reply {
        self.answers += 1;
        let Some(k) = self.waiting.iter().position(|&(i, _)| i == id) else {
            self.unsolicited += 1;
            return Reply::Unsolicited;
        };
        let (_, round) = self.waiting.swap_remove(k);
        if round == self.round {
            Reply::Current
        } else {
            self.stale += 1;
            Reply::Stale
        }
    }

    /// Replies dropped: stale or answering no request.
    pub fn dropped(&self) -> u64 {
        self.stale + self.unsolicited
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_second_answer_after_a_re_request_is_dropped() {
        let mut r = Rounds::new();
        r.next_round();
        r.sent(7);
        // No reply within the timeout: asked again.
        r.sent(7);
        // The first answer after the re-request counts (the late answer
        // to the first request, or the answer to the second).
        assert_eq!(r.received(7), Reply::Current);
        // The other one, in this round or the next, answers nothing.
        assert_eq!(r.received(7), Reply::Unsolicited);
        r.next_round();
        r.sent(7);
        assert_eq!(r.received(7), Reply::Current);
        assert_eq!((r.stale, r.unsolicited), (0, 1));
    }

    #[test]
    fn a_lost_reply_does_not_shift_the_pairing() {
        let mut r = Rounds::new();
        r.next_round();
        r.sent(7); // its reply is lost
        r.sent(7); // asked again
        assert_eq!(r.received(7), Reply::Current);
        // Every later round: its own answer, at once.
        for _ in 0..10 {
            r.next_round();
            r.sent(7);
            assert_eq!(r.received(7), Reply::Current);
        }
        assert_eq!(r.dropped(), 0);
    }

    #[test]
    fn ids_are_paired_independently() {
        let mut r = Rounds::new();
        r.next_round();
        r.sent(1);
        r.sent(2);
        assert_eq!(r.received(2), Reply::Current);
        assert_eq!(r.received(1), Reply::Current);
        assert_eq!(r.received(1), Reply::Unsolicited);
    }

    #[test]
    fn more_answers_than_requests_is_told_at_the_next_round() {
        let mut r = Rounds::new();
        r.next_round();
        r.sent(1);
        r.sent(1); // a re-request: two answers are no extra
        r.received(1);
        r.received(1);
        assert!(!r.next_round());
        r.sent(1);
        r.received(1);
        assert!(!r.next_round());
        r.sent(1);
        r.received(1);
        r.received(1); // a second device, or a copy
        assert!(r.next_round());
        r.sent(1);
        r.foreign_request(); // another host reads it too
        r.received(1);
        r.received(1);
        assert!(!r.next_round());
        // A re-request's late duplicate that lands in the next round is
        // explained by the re-request, not by a second device.
        r.sent(1);
        r.sent(1);
        r.received(1);
        assert!(!r.next_round());
        r.sent(1);
        r.received(1);
        r.received(1);
        assert!(!r.next_round());
    }

    #[test]
    fn a_request_left_waiting_by_an_earlier_round_is_stale() {
        let mut r = Rounds::new();
        r.next_round();
        r.sent(3);
        r.next_round();
        assert_eq!(r.received(3), Reply::Stale);
        assert_eq!(r.received(3), Reply::Unsolicited);
    }
}
