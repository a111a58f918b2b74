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
//! The worker can also do ahead what the rate-limited stages of an update need,
//! for the messages where the pipeline predicts they fall due (the rate limits
//! applied to the messages' times): Ferrari–Canny ε, and the subspace bases a
//! force solve needs (the updates count only their dimensions). Both are pure
//! functions of the analysis and their settings, so the pipeline uses the
//! worker's results when its own rules say they are due there (ε: with the same
//! settings), and computes them itself otherwise. Which thread computes is load
//! balancing only: the worker computes the bases wherever it predicts a solve (its
//! decomposition also gives the rank, so they cost it little more than the rank
//! count it replaces), and evaluates ε when it is well ahead (three quarters of its
//! queue done and waiting), so neither thread idles while the other has it.
//!
//! To the pipeline the worker is a source of analyses like the one computing on
//! the pipeline's thread (the crate-internal `Analyses` trait of
//! `stream/analyses.rs`): the pipeline asks it for each update's analysis and ε and
//! reports what the update's rate-limited stages did; the forecast, the queue and
//! the bookkeeping of what was used stay here. Worker and pipeline compute with the
//! same functions of that module.
//!
//! The live node does not use this: it has no messages ahead of the current one.
//!
//! [`analysis::update`]: crate::analysis::update

use super::analyses::{analyse, evaluate_epsilon, Analyses, Stages, TimedEpsilon};
use crate::analysis::{GraspStatus, GraspWorkspace, SubspaceDetail};
use crate::error::GraspResult;
use crate::model::grasp::GraspModel;
use crate::quality::epsilon::EpsilonSettings;
use nalgebra::DVector;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the speculation did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PrefetchStats {
    /// Analyses queued on the worker.
    pub queued: u64,
    /// Updates that used the worker's analysis.
    pub used: u64,
    /// Worker analyses thrown away (joint values or contact set not those analysed).
    pub discarded: u64,
    /// Ferrari–Canny evaluations done on the worker and used.
    pub epsilon_used: u64,
    /// Ferrari–Canny evaluations done on the worker and not used (ε was not due
    /// there after all, or its settings changed).
    pub epsilon_discarded: u64,
    /// Force solves whose subspace bases the worker computed.
    pub bases_used: u64,
}

/// The rate bounds of an update's stages as they stand when a message is queued,
/// for the forecast of where they fall due.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Schedule {
    /// ε, when it is on.
    pub epsilon: Option<EpsilonSchedule>,
    /// Force solves, when a force stage runs: the shortest time between two
    /// (`None`: every update) and the last solve of the contact set.
    pub solve: Option<(Option<Duration>, Option<Instant>)>,
}

/// The ε part of a [`Schedule`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct EpsilonSchedule {
    /// Shortest time between two evaluations.
    pub period: Duration,
    /// The last evaluation (any contact set).
    pub last: Option<Instant>,
    /// The settings an evaluation of the contact set uses.
    pub settings: EpsilonSettings,
}

/// A Ferrari–Canny evaluation done on the worker.
#[derive(Debug, Clone)]
struct AheadEpsilon {
    /// The settings it was evaluated with.
    settings: EpsilonSettings,
    timed: TimedEpsilon,
}

/// What was predicted for one queued update, and what the worker is asked to do.
#[derive(Debug, Clone, Copy, Default)]
struct Forecast {
    /// ε falls due at this update.
    epsilon_due: bool,
    /// A force solve falls due at this update.
    solve_due: bool,
    /// Evaluate ε with these settings.
    epsilon: Option<EpsilonSettings>,
    /// Compute the subspace bases.
    bases: bool,
}

/// One queued analysis, as the pipeline's side sees it.
struct InFlight {
    epoch: u64,
    seq: u64,
    q: DVector<f64>,
    /// The time of the update it is for (the message's), when known.
    at: Option<Instant>,
    forecast: Forecast,
}

/// What [`Prefetcher::take`] hands back.
struct Taken {
    ws: Box<GraspWorkspace>,
    result: GraspResult<GraspStatus>,
    /// The worker's part of the update beyond the analysis.
    ahead: Ahead,
}

/// What was predicted for an update and what the worker did of it.
#[derive(Debug, Default)]
struct Ahead {
    forecast: Forecast,
    /// ε, if the worker evaluated it.
    epsilon: Option<AheadEpsilon>,
    /// The analysis handed over holds the subspace bases.
    bases: bool,
}

/// A rate bound (ε, force solves) applied ahead of the updates, to the times of
/// the queued messages: where it will fall due, if every queued message becomes
/// an update at its time (as in a fast replay).
#[derive(Debug, Default)]
struct RateForecast {
    /// The last predicted due time.
    last: Option<Instant>,
    /// An update went otherwise than predicted: start again from the real last
    /// time, through the updates still queued.
    stale: bool,
}

impl RateForecast {
    /// Whether an update at `at` falls due under `period`; `actual`: the real last
    /// due time, `queued`: the times of the updates queued before this one.
    fn predict(
        &mut self,
        actual: Option<Instant>,
        queued: impl Iterator<Item = Instant>,
        at: Instant,
        period: Duration,
    ) -> bool {
        let is_due = |last: Option<Instant>, t: Instant| {
            last.is_none_or(|l| t.saturating_duration_since(l) >= period)
        };
        if self.stale {
            self.last = actual;
            for t in queued {
                if is_due(self.last, t) {
                    self.last = Some(t);
                }
            }
            self.stale = false;
        }
        let due = is_due(self.last, at);
        if due {
            self.last = Some(at);
        }
        due
    }
}

struct Job {
    epoch: u64,
    model: Arc<GraspModel>,
    q: DVector<f64>,
    // Boxed: a workspace is 2.8 kB of matrix headers, moved through two channels
    // and the spare list at every message.
    ws: Box<GraspWorkspace>,
    forecast: Forecast,
}

struct Done {
    epoch: u64,
    ws: Box<GraspWorkspace>,
    result: GraspResult<GraspStatus>,
    epsilon: Option<AheadEpsilon>,
}

/// The worker thread and the queue of analyses it owes.
pub(crate) struct Prefetcher {
    jobs: Option<SyncSender<Job>>,
    done: Receiver<Done>,
    worker: Option<JoinHandle<()>>,
    /// Each queued job, oldest first: the worker answers in order.
    in_flight: VecDeque<InFlight>,
    /// Jobs the worker has finished (it counts; `stats.queued` minus this is
    /// how far behind it is).
    finished: Arc<AtomicU64>,
    /// Workspaces of the current contact set, free for the next job.
    // Boxes, not values: each moves on into a job as a pointer.
    #[allow(clippy::vec_box)]
    spare: Vec<Box<GraspWorkspace>>,
    spare_epoch: u64,
    /// The joint values after every queued message.
    predicted: DVector<f64>,
    depth: usize,
    /// The ε and force-solve rate bounds applied ahead to the queued messages.
    epsilon_forecast: RateForecast,
    solve_forecast: RateForecast,
    /// What was predicted and done ahead for the update being run.
    current: Ahead,
    pub(crate) stats: PrefetchStats,
    /// Tests: hand the worker every extra piece of work (the load rule depends on
    /// timing).
    pub(crate) always_extra: bool,
}

impl Prefetcher {
    /// Starts the worker; at most `depth` analyses are queued at once.
    pub(crate) fn new(depth: usize, nq: usize) -> std::io::Result<Self> {
        let depth = depth.max(1);
        let (jobs, jobs_rx) = sync_channel::<Job>(depth);
        let (done_tx, done) = sync_channel::<Done>(depth);
        let finished = Arc::new(AtomicU64::new(0));
        let finished_w = Arc::clone(&finished);
        let worker = std::thread::Builder::new()
            .name("graspkit-prefetch".into())
            .spawn(move || {
                for mut job in jobs_rx {
                    // As the pipeline: the bases for a solve (computed only
                    // after complete maps), ε only after a complete analysis.
                    let detail = if job.forecast.bases {
                        SubspaceDetail::Bases
                    } else {
                        SubspaceDetail::RankOnly
                    };
                    let result = analyse(&job.model, &mut job.ws, job.q.as_slice(), detail);
                    let epsilon = match (&result, job.forecast.epsilon) {
                        (Ok(GraspStatus::Ok), Some(settings)) => Some(AheadEpsilon {
                            settings,
                            timed: evaluate_epsilon(&job.model, &job.ws, &settings),
                        }),
                        _ => None,
                    };
                    let d = Done {
                        epoch: job.epoch,
                        ws: job.ws,
                        result,
                        epsilon,
                    };
                    finished_w.fetch_add(1, Ordering::Release);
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
            finished,
            spare: Vec::new(),
            spare_epoch: 0,
            predicted: DVector::zeros(nq),
            depth,
            epsilon_forecast: RateForecast::default(),
            solve_forecast: RateForecast::default(),
            current: Ahead::default(),
            stats: PrefetchStats::default(),
            always_extra: false,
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

    /// Whether the worker has time for more than the analyses: at least three
    /// quarters of the queue done and waiting for the pipeline. An ε evaluation
    /// takes as long as about a hundred analyses; with fewer results in hand the
    /// pipeline would run dry while the worker is on it (measured: a half-full
    /// queue as the bar left each thread waiting 12 % of the time).
    pub(crate) fn has_slack(&self) -> bool {
        if self.always_extra {
            return true;
        }
        let behind = self
            .stats
            .queued
            .saturating_sub(self.finished.load(Ordering::Acquire));
        let ready = (self.in_flight.len() as u64).saturating_sub(behind);
        4 * ready >= 3 * self.depth as u64
    }

    /// Starts the forecasts again from the real last times (the settings changed).
    pub(crate) fn restart_forecasts(&mut self) {
        self.epsilon_forecast.stale = true;
        self.solve_forecast.stale = true;
    }

    /// Where the rate bounds of `schedule` fall due at an update at `at`, if every
    /// queued message becomes an update at its time; and the extra work the worker
    /// takes for it.
    fn forecast(&mut self, at: Option<Instant>, schedule: &Schedule) -> Forecast {
        let mut forecast = Forecast::default();
        let Some(at) = at else {
            return forecast;
        };
        if self.in_flight.is_empty() {
            // Nothing queued: the real last times are the whole story.
            self.restart_forecasts();
        }
        // The queued updates' times, walked only when a forecast starts again.
        let in_flight = &self.in_flight;
        let queued = || in_flight.iter().filter_map(|f| f.at);
        if let Some(e) = &schedule.epsilon {
            forecast.epsilon_due = self
                .epsilon_forecast
                .predict(e.last, queued(), at, e.period);
        }
        if let Some((period, last)) = schedule.solve {
            forecast.solve_due = match period {
                None => true,
                Some(period) => self.solve_forecast.predict(last, queued(), at, period),
            };
        }
        // The bases wherever a solve falls due: the decomposition that gives them
        // also gives the rank, which the worker would otherwise count for nothing
        // (the pipeline then decomposes P again on its own thread). ε only with
        // slack.
        forecast.bases = forecast.solve_due;
        if forecast.epsilon_due && self.has_slack() {
            forecast.epsilon = schedule.epsilon.map(|e| e.settings);
        }
        forecast
    }

    /// Queues the analysis of the predicted joint values for contact set `epoch`,
    /// those after message `seq` (an update at `at`, if known); where `schedule`'s
    /// rate bounds fall due at that update, the worker may do that work too.
    pub(crate) fn queue(
        &mut self,
        epoch: u64,
        seq: u64,
        model: &Arc<GraspModel>,
        at: Option<Instant>,
        schedule: &Schedule,
    ) {
        let forecast = self.forecast(at, schedule);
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
            .unwrap_or_else(|| Box::new(GraspWorkspace::new(model)));
        let job = Job {
            epoch,
            model: Arc::clone(model),
            q: self.predicted.clone(),
            ws,
            forecast,
        };
        if jobs.send(job).is_ok() {
            self.in_flight.push_back(InFlight {
                epoch,
                seq,
                q: self.predicted.clone(),
                at,
                forecast,
            });
            self.stats.queued += 1;
        } else {
            // The worker is gone (it cannot panic in `update`, but never rely on
            // it): analyse on this thread from now on.
            self.jobs = None;
        }
    }

    /// The worker's analysis of `q` for contact set `epoch`, if one was queued.
    /// Older queued analyses are thrown away; later ones stay queued.
    fn take(&mut self, epoch: u64, q: &DVector<f64>) -> Option<Taken> {
        let same = |a: &DVector<f64>| {
            a.len() == q.len()
                && a.iter()
                    .zip(q.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits())
        };
        let pos = self
            .in_flight
            .iter()
            .position(|f| f.epoch == epoch && same(&f.q))?;
        for _ in 0..pos {
            self.in_flight.pop_front();
            let d = self.done.recv().ok()?;
            self.discard(d);
        }
        let f = self.in_flight.pop_front()?;
        let d = self.done.recv().ok()?;
        debug_assert_eq!(d.epoch, epoch);
        self.stats.used += 1;
        Some(Taken {
            ws: d.ws,
            result: d.result,
            ahead: Ahead {
                forecast: f.forecast,
                epsilon: d.epsilon,
                bases: false,
            },
        })
    }

    /// Throws away the queued analyses of messages before `seq`: that message has
    /// been applied, so no later update analyses their joint values (with coalesced
    /// updates most are never asked for, and would fill the queue).
    pub(crate) fn retire_before(&mut self, seq: u64) {
        while self.in_flight.front().is_some_and(|f| f.seq < seq) {
            self.in_flight.pop_front();
            let Ok(d) = self.done.recv() else {
                self.in_flight.clear();
                return;
            };
            self.discard(d);
        }
    }

    fn discard(&mut self, d: Done) {
        self.stats.discarded += 1;
        if d.epsilon.is_some() {
            self.stats.epsilon_discarded += 1;
        }
        self.recycle(d.epoch, d.ws);
    }

    /// Returns a workspace of contact set `epoch` for reuse.
    fn recycle(&mut self, epoch: u64, ws: Box<GraspWorkspace>) {
        if epoch == self.spare_epoch && self.spare.len() <= self.depth {
            self.spare.push(ws);
        }
    }

    /// Throws every queued analysis away (the contact set changed).
    pub(crate) fn clear(&mut self) {
        while self.in_flight.pop_front().is_some() {
            let Ok(d) = self.done.recv() else {
                self.in_flight.clear();
                break;
            };
            self.discard(d);
        }
        self.spare.clear();
        self.restart_forecasts();
    }
}

impl Analyses for Prefetcher {
    /// The worker's analysis when it made the one asked for (the same numbers),
    /// else one computed here.
    fn analyse(
        &mut self,
        model: &GraspModel,
        model_id: u64,
        ws: &mut Box<GraspWorkspace>,
        q: &DVector<f64>,
        detail: SubspaceDetail,
    ) -> GraspResult<GraspStatus> {
        match self.take(model_id, q) {
            Some(mut t) => {
                std::mem::swap(ws, &mut t.ws);
                self.recycle(model_id, t.ws);
                self.current = t.ahead;
                self.current.bases = ws.subspaces.has_bases();
                t.result
            }
            None => {
                self.current = Ahead::default();
                analyse(model, ws, q.as_slice(), detail)
            }
        }
    }

    /// The worker's ε when it evaluated it with `settings` (the same value), else
    /// one evaluated here.
    fn epsilon(
        &mut self,
        model: &GraspModel,
        ws: &GraspWorkspace,
        settings: &EpsilonSettings,
    ) -> TimedEpsilon {
        match self.current.epsilon.take() {
            Some(a) if a.settings == *settings => {
                self.stats.epsilon_used += 1;
                a.timed
            }
            other => {
                if other.is_some() {
                    self.stats.epsilon_discarded += 1;
                }
                evaluate_epsilon(model, ws, settings)
            }
        }
    }

    /// Counts what the worker did for the update that went unused, and starts a
    /// forecast again where the update went otherwise than predicted.
    fn finish(&mut self, stages: Stages) {
        let ahead = std::mem::take(&mut self.current);
        if stages
            .epsilon
            .is_some_and(|evaluated| evaluated != ahead.forecast.epsilon_due)
        {
            self.epsilon_forecast.stale = true;
        }
        if stages.solved != ahead.forecast.solve_due {
            self.solve_forecast.stale = true;
        }
        if ahead.epsilon.is_some() {
            self.stats.epsilon_discarded += 1;
        }
        if stages.solved && ahead.bases {
            // The pipeline's own analyses count the dimensions only.
            self.stats.bases_used += 1;
        }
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
