//! Speculative grasp analysis on a second thread, for offline replay.
//!
//! Replay knows the joint states to come. While the pipeline finishes one update
//! (force solve, ε, output, writing), a worker thread runs [`analysis::update`] for
//! the joint values the next messages will produce. The pipeline then takes the
//! worker's workspace instead of computing, but only when the contact set and the
//! joint values are bit for bit those it is about to analyse: `update` is a pure
//! function of (model, q), so the results are exactly those of the sequential path,
//! whatever the worker guessed. A wrong guess costs the worker's time, never a
//! different result.
//!
//! The live node does not use this: it has no messages ahead of the current one.
//!
//! [`analysis::update`]: crate::analysis::update

use crate::analysis::{update, GraspStatus, GraspWorkspace};
use crate::error::GraspResult;
use crate::grasp::GraspModel;
use nalgebra::DVector;
use std::collections::VecDeque;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// What the speculation did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PrefetchStats {
    /// Analyses queued on the worker.
    pub queued: u64,
    /// Updates that used the worker's analysis.
    pub used: u64,
    /// Worker analyses thrown away (joint values or contact set not those analysed).
    pub discarded: u64,
}

struct Job {
    epoch: u64,
    model: Arc<GraspModel>,
    q: DVector<f64>,
    ws: GraspWorkspace,
}

struct Done {
    epoch: u64,
    ws: GraspWorkspace,
    result: GraspResult<GraspStatus>,
}

/// The worker thread and the queue of analyses it owes.
pub(crate) struct Prefetcher {
    jobs: Option<SyncSender<Job>>,
    done: Receiver<Done>,
    worker: Option<JoinHandle<()>>,
    /// (contact set, message sequence number, q) of each queued job, oldest first:
    /// the worker answers in order.
    in_flight: VecDeque<(u64, u64, DVector<f64>)>,
    /// Workspaces of the current contact set, free for the next job.
    spare: Vec<GraspWorkspace>,
    spare_epoch: u64,
    /// The joint values after every queued message.
    predicted: DVector<f64>,
    depth: usize,
    pub(crate) stats: PrefetchStats,
}

impl Prefetcher {
    /// Starts the worker; at most `depth` analyses are queued at once.
    pub(crate) fn new(depth: usize, nq: usize) -> std::io::Result<Self> {
        let depth = depth.max(1);
        let (jobs, jobs_rx) = sync_channel::<Job>(depth);
        let (done_tx, done) = sync_channel::<Done>(depth);
        let worker = std::thread::Builder::new()
            .name("graspkit-prefetch".into())
            .spawn(move || {
                for mut job in jobs_rx {
                    let result = update(&job.model, &mut job.ws, job.q.as_slice());
                    let d = Done {
                        epoch: job.epoch,
                        ws: job.ws,
                        result,
                    };
                    if done_tx.send(d).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Prefetcher {
            jobs: Some(jobs),
            done,
            worker: Some(worker),
            in_flight: VecDeque::with_capacity(depth),
            spare: Vec::new(),
            spare_epoch: 0,
            predicted: DVector::zeros(nq),
            depth,
            stats: PrefetchStats::default(),
        })
    }

    /// The joint values the queued messages lead to, starting from `current` when
    /// nothing is queued. The caller applies the next message to it.
    pub(crate) fn predicted_mut(&mut self, current: &DVector<f64>) -> Option<&mut DVector<f64>> {
        if self.in_flight.len() >= self.depth {
            return None;
        }
        if self.in_flight.is_empty() {
            self.predicted.copy_from(current);
        }
        Some(&mut self.predicted)
    }

    /// Queues the analysis of the predicted joint values for contact set `epoch`,
    /// those after message `seq`.
    pub(crate) fn queue(&mut self, epoch: u64, seq: u64, model: &Arc<GraspModel>) {
        let Some(jobs) = self.jobs.as_ref() else {
            return;
        };
        if self.spare_epoch != epoch {
            self.spare.clear();
            self.spare_epoch = epoch;
        }
        let ws = self
            .spare
            .pop()
            .unwrap_or_else(|| GraspWorkspace::new(model));
        let job = Job {
            epoch,
            model: Arc::clone(model),
            q: self.predicted.clone(),
            ws,
        };
        if jobs.send(job).is_ok() {
            self.in_flight
                .push_back((epoch, seq, self.predicted.clone()));
            self.stats.queued += 1;
        } else {
            // The worker is gone (it cannot panic in `update`, but never rely on
            // it): analyse on this thread from now on.
            self.jobs = None;
        }
    }

    /// The worker's analysis of `q` for contact set `epoch`, if one was queued.
    /// Older queued analyses are thrown away; later ones stay queued.
    pub(crate) fn take(
        &mut self,
        epoch: u64,
        q: &DVector<f64>,
    ) -> Option<(GraspWorkspace, GraspResult<GraspStatus>)> {
        let same = |a: &DVector<f64>| {
            a.len() == q.len()
                && a.iter()
                    .zip(q.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits())
        };
        let pos = self
            .in_flight
            .iter()
            .position(|(e, _, a)| *e == epoch && same(a))?;
        for _ in 0..pos {
            self.in_flight.pop_front();
            let d = self.done.recv().ok()?;
            self.stats.discarded += 1;
            self.recycle(d.epoch, d.ws);
        }
        self.in_flight.pop_front();
        let d = self.done.recv().ok()?;
        debug_assert_eq!(d.epoch, epoch);
        self.stats.used += 1;
        Some((d.ws, d.result))
    }

    /// Throws away the queued analyses of messages before `seq`: that message has
    /// been applied, so no later update analyses their joint values (with coalesced
    /// updates most are never asked for, and would fill the queue).
    pub(crate) fn retire_before(&mut self, seq: u64) {
        while self.in_flight.front().is_some_and(|(_, s, _)| *s < seq) {
            self.in_flight.pop_front();
            let Ok(d) = self.done.recv() else {
                self.in_flight.clear();
                return;
            };
            self.stats.discarded += 1;
            self.recycle(d.epoch, d.ws);
        }
    }

    /// Returns a workspace of contact set `epoch` for reuse.
    pub(crate) fn recycle(&mut self, epoch: u64, ws: GraspWorkspace) {
        if epoch == self.spare_epoch && self.spare.len() <= self.depth {
            self.spare.push(ws);
        }
    }

    /// Throws every queued analysis away (the contact set changed).
    pub(crate) fn clear(&mut self) {
        while self.in_flight.pop_front().is_some() {
            if self.done.recv().is_err() {
                self.in_flight.clear();
                break;
            }
            self.stats.discarded += 1;
        }
        self.spare.clear();
    }
}

impl Drop for Prefetcher {
    fn drop(&mut self) {
        // Closing the job channel ends the worker's loop; answers still owed are
        // dropped with the receiver.
        self.jobs = None;
        self.clear();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}
