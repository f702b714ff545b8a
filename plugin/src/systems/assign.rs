//! `LanternSystems::Assign`: the per-cluster light lists of the kept lights
//! ([`cluster::assign_lights_threaded`]'s shares, on helper threads kept
//! between frames), the light array (`pack::finish_light_arrays`, on the
//! calling thread while the helpers start: `Cull`'s records, put in the
//! kept order where `Rank` changed the candidates, and the bounds and
//! entities) and, for per-vertex shading, the outside lights in their
//! world-space grid ([`cluster::append_outside_grid`]). Input: the ranked
//! [`VisibleLights`] and the view's cluster grid; output: [`PackedLights::lists`],
//! `lights` (where rearranged), `bounds`, `entities` and `kinds`.
//!
//! **Assigning while `Cull` runs.** The calling thread walks the lights in
//! `Cull` while the helpers would sleep. So, on a frame that follows one
//! whose kept lights were `Cull`'s own candidates, the fused `Cull` sends
//! every [`AHEAD_CHUNK`] candidates' bounds to a helper as it finds them
//! ([`AssignScratch::begin_ahead`]), and the helper assigns them then.
//! `Assign` then takes the chunks left and joins the shares, in one of two
//! ways:
//!
//! - the kept lights are exactly what `Cull` sent (`VisibleLights`
//!   unchanged since `Cull`: under the budget and already in `Rank`'s
//!   order): the shares are joined as `Assign` joins its own;
//! - `Rank`, and nothing else, reordered them and dropped at most half
//!   ([`AssignScratch::end_rank`]), and the frame before was reordered too,
//!   so the helper recorded where each light's pairs end: the shares are
//!   joined in the kept order, each kept light found by its place among the
//!   candidates (`Candidate::order`; [`cluster::join_shares_permuted`]).
//!
//! Either gives the lists `Assign` builds itself, so the result does not
//! depend on the path or the thread count. Otherwise the helper's work is
//! dropped and the lists are built as on any other frame.
//!
//! `Cull`'s order is `Rank`'s for lights spawned in order (see
//! [`cluster::rank_lights`]). Once a light is despawned (its table moves
//! the last light into the gap) or one is spawned into a reused entity
//! slot, the visible lights usually come out of key order, and `Rank` sorts
//! them every frame; over the budget `Rank` drops lights. Those frames take
//! the second way.
//!
//! **Kept runs.** On this path each chunk's lights also keep their cluster
//! runs from frame to frame ([`LightingSettings::reuse_runs`]): chunk `k`'s
//! cache is taken by whichever thread assigns chunk `k`, and a light whose
//! bound moved less than its certified margin since has its runs copied
//! from it instead of walked ([`cluster::ReuseCache`]). The caches hold
//! 72 bytes a candidate, and 8 bytes a run. Each cache also records
//! the lights whose runs changed since the frame before. Where last frame's
//! lists were made the same way from the same places (the same candidate
//! count, not reordered, and every place's runs known), those changes
//! patch last frame's lists instead of a join of the shares
//! ([`cluster::patch_lists`]): on `peer-bevy`'s scenes 2 to 4 a frame
//! changes a few lights' runs, and the patch copies the rest of the lists
//! in spans.
//!
//! The indexed `Cull` does not start the helper: its candidates all come
//! from its exact test at its end. Tried (`peer-bevy --levels
//! --alternate-ahead`, scene 5): the helper, woken as that `Cull` starts,
//! found its chunks only at the end, slowed `Cull` beside it, and left
//! `Assign` nine chunks of 128 heavy lights to balance; the stages were
//! 15–21% slower in three runs
//! (`benches/peer-bevy/results/2026-12-24/ahead-indexed-tried-within-process.txt`).

use super::{Candidate, PackedLights, VisibleLights, pack};
use crate::cluster::{self, AssignBuffers, ClusterLayout, ClusterLists, ConeBound, HasBound, LightBound};
use crate::cluster::{ReuseCache, ReuseCounts};
use crate::settings::{AssignSplit, LightingSettings, LightingStats, ShadingMode};
use bevy_ecs::change_detection::Tick;
use bevy_ecs::prelude::*;
use crossbeam::channel::{Receiver, Sender, TryRecvError};
use crossbeam::utils::CachePadded;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Lights per chunk that the fused `Cull` hands a helper while it runs (see the module docs).
pub const AHEAD_CHUNK: usize = 128;

/// How long a helper assigning during `Cull` sleeps when it has caught up
/// with the chunks sent (polling: a helper blocked on the channel would make
/// every send a system call on `Cull`'s thread).
const AHEAD_POLL: Duration = Duration::from_micros(30);

/// A chunk of candidates' bounds: its number and the bounds.
type Chunk = (u32, ChunkBounds);

/// Candidates' bounds as `Cull` sends them: 16 bytes a point light, and the
/// cone besides for a spot. Every byte is written once more on `Cull`'s
/// thread: with whole 56-byte [`LightBound`]s, a probe whose helper assigned
/// nothing put `Cull`'s extra time at 0.07–0.11 ms on `peer-bevy`'s scene 2
/// (10,000 visible lights), the helper's wake included.
#[derive(Default)]
pub struct ChunkBounds {
    /// Each light's bounding sphere: centre and radius.
    spheres: Vec<[f32; 4]>,
    /// The spot lights' cones, each with its light's place in `spheres`.
    cones: Vec<(u32, ConeBound)>,
}

impl ChunkBounds {
    fn with_capacity() -> Self {
        Self {
            spheres: Vec::with_capacity(AHEAD_CHUNK),
            cones: Vec::new(),
        }
    }

    fn clear(&mut self) {
        self.spheres.clear();
        self.cones.clear();
    }

    #[inline(always)]
    fn push(&mut self, b: &LightBound) {
        if let Some(cone) = &b.cone {
            self.cones.push((self.spheres.len() as u32, *cone));
        }
        self.spheres.push(b.center.extend(b.radius).to_array());
    }

    /// The bounds again, in order.
    fn bounds(&self) -> impl Iterator<Item = LightBound> + '_ {
        let mut cones = self.cones.iter().peekable();
        (0u32..)
            .zip(&self.spheres)
            .map(move |(j, &[x, y, z, radius])| LightBound {
                center: glam::Vec3::new(x, y, z),
                radius,
                cone: cones.next_if(|(at, _)| *at == j).map(|(_, c)| *c),
            })
    }
}

/// `Assign`'s buffers, kept between frames, and its helper threads. A
/// resource, because the fused `Cull` starts the assignment early on a helper
/// (see the module docs).
#[derive(Resource, Default)]
pub struct AssignScratch {
    /// The kept lights themselves while the shares read their bounds: the
    /// candidates are moved out of [`VisibleLights`] into this `Arc` (the
    /// `Vec`s swapped, no copy), shared with the helpers, and moved back
    /// once every helper has handed its clone back. (A copy of the bounds
    /// gathered first cost about 60 µs at 10,000 kept lights, on the calling
    /// thread before any share started.)
    candidates: Arc<Vec<Candidate>>,
    /// The view's cluster grid as the helpers read it (copied when the projection changes).
    layout: Option<Arc<ClusterLayout>>,
    /// One buffer per share: the calling thread's first, then one per helper.
    shares: Vec<cluster::AssignBuffers>,
    /// The shares' block counter.
    next: Arc<AtomicUsize>,
    helpers: Vec<Helper>,
    /// A helper thread failed to start: none is tried again (the warning is logged once).
    no_more_helpers: bool,
    /// The outside lights' boxes, while their grid is built (per-vertex shading).
    outside: Vec<(u32, glam::Vec3, glam::Vec3)>,
    /// The assignment `Cull` started this frame, for `Assign` to finish.
    ahead: Option<AheadState>,
    /// `VisibleLights`' change tick when the fused `Cull` ended this frame
    /// (`None` after the indexed path, or without a view).
    cull_tick: Option<Tick>,
    /// `VisibleLights`' change tick when either `Cull` path ended this frame:
    /// while it stands, the records `Cull` wrote are in the candidates' order.
    arrays_tick: Option<Tick>,
    /// The records' second buffer, for putting them in the kept order.
    spare_records: Vec<crate::gpu::GpuLight>,
    /// Its change tick after `Rank`, where `Rank` was the only system that
    /// changed it since `Cull` (it reorders and drops candidates, nothing else).
    rank_tick: Option<Tick>,
    /// How many candidates the fused `Cull` found this frame.
    cull_candidates: usize,
    /// Whether next frame's assignment during `Cull` records each light's
    /// end (this frame's kept lights were `Cull`'s candidates reordered).
    ends_next: bool,
    /// The kept lights' places among `Cull`'s candidates, and which of those
    /// were kept, for a reordered finish.
    order: Vec<u32>,
    placed: Vec<bool>,
    /// Whether next frame's `Cull` starts the assignment: this frame's kept
    /// lights were the fused `Cull`'s candidates, untouched or reordered by
    /// `Rank` with at least half kept, and enough for two threads.
    ahead_next: bool,
    /// Whether the next assignment records runs ([`cluster::assign_in_runs`] of this frame's lists).
    last_runs: bool,
    /// Emptied chunks, back from the threads that assigned them, for the next `Cull` to fill.
    spare_chunks: Option<(Sender<ChunkBounds>, Receiver<ChunkBounds>)>,
    /// The point lights' kept runs, one cache per chunk ([`ReusePlan`]).
    reuse_caches: Arc<Vec<CachePadded<Mutex<ReuseCache>>>>,
    /// Numbers the grid (and `exact` flag) the caches are for: a new shared layout, or another flag, is a new number.
    reuse_generation: u64,
    reuse_exact: bool,
    /// Candidates of the last `Cull` (what the caches are sized for).
    reuse_lights: usize,
    /// Frames that assigned during `Cull`.
    reuse_frame: u32,
    /// What the lists in `PackedLights` were made from, where the next
    /// frame may patch them; `None` where it may not.
    patch_base: Option<PatchBase>,
    /// The changes gathered from the caches, and the lists' second buffer, for a patch.
    changes: Vec<(u32, u32, bool)>,
    spare_lists: ClusterLists,
}

/// What an assignment started during `Cull` assigns with: the helper and
/// `Assign` both take its chunks through it.
#[derive(Clone)]
struct AheadPlan {
    layout: Arc<ClusterLayout>,
    /// The directional light count: chunk `k`'s first light is written as
    /// `index_base + k · AHEAD_CHUNK`.
    index_base: u32,
    exact: bool,
    runs: bool,
    /// Record where each light's pairs end ([`AssignBuffers::add_block`]'s
    /// `ends`), for kept lights that `Rank` reorders ([`cluster::join_shares_permuted`]).
    ends: bool,
    /// The lights' kept runs ([`LightingSettings::reuse_runs`]), or `None`.
    reuse: Option<ReusePlan>,
}

/// The kept runs of an assignment during `Cull`: one cache per chunk (the
/// chunks are numbered in `Cull`'s order, which stays the same from frame to
/// frame while the visible lights do), each taken by the one thread that
/// assigns its chunk.
#[derive(Clone)]
struct ReusePlan {
    caches: Arc<Vec<CachePadded<Mutex<ReuseCache>>>>,
    /// The grid and `exact` flag the caches are for.
    generation: u64,
    frame: u32,
}

impl AheadPlan {
    /// Assigns chunks from `chunks` into `buf` until the channel is closed
    /// and empty, or (`cancel`) until told to stop; an empty open channel is
    /// polled every [`AHEAD_POLL`] (the helper, while `Cull` still finds
    /// lights). Emptied chunks go back to `spare`.
    fn take_chunks(
        &self,
        chunks: &Receiver<Chunk>,
        spare: &Sender<ChunkBounds>,
        cancel: Option<&AtomicBool>,
        buf: &mut AssignBuffers,
    ) -> ReuseCounts {
        let mut own = buf.begin(self.layout.cluster_count());
        let counts = if self.runs {
            self.take_chunks_as::<true>(chunks, spare, cancel, &mut own)
        } else {
            self.take_chunks_as::<false>(chunks, spare, cancel, &mut own)
        };
        own.end(buf);
        counts
    }

    fn take_chunks_as<const RUNS: bool>(
        &self,
        chunks: &Receiver<Chunk>,
        spare: &Sender<ChunkBounds>,
        cancel: Option<&AtomicBool>,
        own: &mut AssignBuffers,
    ) -> ReuseCounts {
        let mut counts = ReuseCounts::default();
        loop {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return counts;
            }
            match chunks.try_recv() {
                Ok((k, mut bounds)) => {
                    let first = self.index_base + k * AHEAD_CHUNK as u32;
                    let (layout, exact, kk, ends) = (&self.layout, self.exact, k as usize, self.ends);
                    match self.reuse.as_ref().and_then(|r| Some((r, r.caches.get(kk)?))) {
                        Some((plan, cache)) => {
                            // Only this thread assigns chunk `k`: the lock is never contended.
                            let mut cache = cache.lock().unwrap_or_else(|e| e.into_inner());
                            let at = (plan.generation, plan.frame);
                            let lights = bounds.bounds();
                            counts.add(
                                own.add_block_reusing::<RUNS>(layout, exact, kk, lights, first, ends, &mut cache, at),
                            );
                        }
                        None => {
                            // No cache for this chunk: its lights' changes are not known.
                            counts.unknown += self.reuse.is_some() as u32 * bounds.spheres.len() as u32;
                            own.add_block::<RUNS>(layout, exact, kk, bounds.bounds(), first, ends);
                        }
                    }
                    bounds.clear();
                    let _ = spare.send(bounds);
                }
                Err(TryRecvError::Disconnected) => return counts,
                Err(TryRecvError::Empty) => std::thread::park_timeout(AHEAD_POLL),
            }
        }
    }
}

/// What `Assign` needs of the assignment `Cull` started.
struct AheadState {
    plan: AheadPlan,
    /// The chunks the helper has not taken yet (the channel is closed when `Cull` ends).
    chunks: Receiver<Chunk>,
    /// Set to stop the helper (the kept lights are not what `Cull` sent).
    cancel: Arc<AtomicBool>,
    /// Candidates sent.
    lights: usize,
}

/// The fused `Cull`'s end of an assignment started during it: it collects
/// the candidates' bounds into chunks and sends each full one.
pub struct AheadSink {
    chunks: Sender<Chunk>,
    spare: Receiver<ChunkBounds>,
    current: ChunkBounds,
    /// Candidates sent (every chunk but the last is full, so this also numbers the next).
    sent: usize,
}

impl AheadSink {
    /// One more candidate's bound (candidates in `Cull`'s order).
    #[inline]
    pub fn push(&mut self, bound: &LightBound) {
        self.current.push(bound);
        if self.current.spheres.len() == AHEAD_CHUNK {
            self.send();
        }
    }

    #[inline(never)]
    fn send(&mut self) {
        let next = self.spare.try_recv().unwrap_or_else(|_| ChunkBounds::with_capacity());
        self.send_and_refill(next);
    }

    /// Sends the current chunk, and starts `next`.
    fn send_and_refill(&mut self, next: ChunkBounds) {
        let chunk = std::mem::replace(&mut self.current, next);
        let k = (self.sent / AHEAD_CHUNK) as u32;
        self.sent += chunk.spheres.len();
        // The receivers live in `AssignScratch` until `Assign` has taken every chunk.
        let _ = self.chunks.send((k, chunk));
    }
}

/// What a helper is sent: a share of an assignment, or the chunks of one
/// that `Cull` started.
enum Work {
    Share(Job),
    Ahead(AheadJob),
}

/// A helper's job during `Cull`: the chunks, as they come.
struct AheadJob {
    plan: AheadPlan,
    chunks: Receiver<Chunk>,
    spare: Sender<ChunkBounds>,
    cancel: Arc<AtomicBool>,
    buf: AssignBuffers,
    sent: Instant,
    started: Duration,
    /// What the helper's chunks took ([`ReuseCounts`]).
    counts: ReuseCounts,
}

impl AheadJob {
    fn run(&mut self) {
        self.counts = self
            .plan
            .take_chunks(&self.chunks, &self.spare, Some(&self.cancel), &mut self.buf);
    }
}

/// One helper's job: a share of an assignment.
struct Job {
    layout: Arc<ClusterLayout>,
    candidates: Arc<Vec<Candidate>>,
    next: Arc<AtomicUsize>,
    index_base: u32,
    exact: bool,
    block: usize,
    runs: bool,
    buf: cluster::AssignBuffers,
    /// When the job was sent, and how long after that the helper started on it.
    sent: Instant,
    started: Duration,
}

impl Job {
    /// The share this job runs, as the calling thread runs its own.
    fn share(&self) -> cluster::AssignShare<'_, Candidate> {
        cluster::AssignShare {
            layout: &self.layout,
            bounds: &self.candidates,
            index_base: self.index_base,
            exact: self.exact,
            block: self.block,
            runs: self.runs,
            next: &self.next,
        }
    }
}

/// A thread kept between frames that runs assignment shares ([`cluster::assign_share`]).
/// It waits on a crossbeam channel; it ends when its `AssignScratch` is dropped
/// (the job channel closes).
struct Helper {
    jobs: Sender<Work>,
    /// The finished work, with the job's `Arc`s handed back so the
    /// candidates can go back to [`VisibleLights`] once every helper is done with them.
    done: Receiver<Work>,
    /// The thread, to wake it when `Cull` has sent its last chunk.
    thread: std::thread::Thread,
}

impl Helper {
    fn spawn() -> Option<Self> {
        let (jobs, job_rx) = crossbeam::channel::bounded::<Work>(1);
        let (done_tx, done) = crossbeam::channel::bounded::<Work>(1);
        let spawned = std::thread::Builder::new()
            .name("lantern-assign".into())
            .spawn(move || {
                for mut work in job_rx {
                    match &mut work {
                        Work::Share(job) => {
                            job.started = job.sent.elapsed();
                            let mut buf = std::mem::take(&mut job.buf);
                            cluster::assign_share(&job.share(), &mut buf);
                            job.buf = buf;
                        }
                        Work::Ahead(job) => {
                            job.started = job.sent.elapsed();
                            job.run();
                        }
                    }
                    if done_tx.send(work).is_err() {
                        return;
                    }
                }
            });
        match spawned {
            Ok(handle) => Some(Self {
                jobs,
                done,
                thread: handle.thread().clone(),
            }),
            Err(e) => {
                log::warn!(
                    "lantern: could not start a cluster assignment thread ({e}); assigning on the threads there are"
                );
                None
            }
        }
    }

    /// The finished job. The calling thread has nothing else to do, so it
    /// spins for up to [`SPIN_WAIT`] before it sleeps: a sleeping thread
    /// wakes about 10 µs after the reply on the machine this project is
    /// measured on. `None`: the helper is gone (it panicked).
    fn wait(&self) -> Option<Work> {
        let start = Instant::now();
        let mut spins = 0u32;
        loop {
            match self.done.try_recv() {
                Ok(job) => return Some(job),
                Err(TryRecvError::Disconnected) => return None,
                Err(TryRecvError::Empty) => {}
            }
            spins += 1;
            if spins.is_multiple_of(64) && start.elapsed() > SPIN_WAIT {
                return self.done.recv().ok();
            }
            std::hint::spin_loop();
        }
    }
}

/// How long the calling thread spins for a helper's share before it sleeps.
const SPIN_WAIT: Duration = Duration::from_micros(500);

impl AssignScratch {
    /// The view's cluster grid as the helpers read it (copied when the projection changes).
    fn shared_layout(&mut self, layout: &ClusterLayout) -> Arc<ClusterLayout> {
        match &self.layout {
            Some(l) if l.same_projection(layout) => l.clone(),
            _ => {
                let l = Arc::new(layout.clone());
                self.layout = Some(l.clone());
                self.reuse_generation += 1;
                l
            }
        }
    }

    /// Starts this frame's assignment on a helper while the fused `Cull` runs
    /// (see the module docs), if last frame's kept lights were its candidates,
    /// in its order or reordered, and enough for two threads: the sink
    /// `Cull` pushes every candidate's bound into, in order, and hands back
    /// to [`Self::end_ahead`]. `index_base`: the directional light count.
    pub fn begin_ahead(
        &mut self,
        layout: &ClusterLayout,
        settings: &LightingSettings,
        index_base: u32,
    ) -> Option<AheadSink> {
        if let Some(stale) = self.ahead.take() {
            // `Assign` did not run after last frame's `Cull`.
            self.cancel_ahead(stale);
        }
        if !self.ahead_next || settings.threads < 2 || !settings.assign_during_cull {
            return None;
        }
        if self.helpers.is_empty() && !self.no_more_helpers {
            match Helper::spawn() {
                Some(h) => self.helpers.push(h),
                None => self.no_more_helpers = true,
            }
        }
        self.helpers.first()?;
        self.shares.resize_with(self.shares.len().max(2), Default::default);
        let (spare_tx, spare_rx) = self
            .spare_chunks
            .get_or_insert_with(crossbeam::channel::unbounded)
            .clone();
        let (chunks_tx, chunks) = crossbeam::channel::unbounded();
        let layout = self.shared_layout(layout);
        let cancel = Arc::new(AtomicBool::new(false));
        let plan = AheadPlan {
            layout,
            index_base,
            exact: settings.exact_cells,
            runs: self.last_runs,
            ends: self.ends_next,
            reuse: settings.reuse_runs.then(|| self.reuse_plan(settings.exact_cells)),
        };
        let job = AheadJob {
            plan: plan.clone(),
            chunks: chunks.clone(),
            spare: spare_tx,
            cancel: cancel.clone(),
            buf: std::mem::take(&mut self.shares[1]),
            sent: Instant::now(),
            started: Duration::ZERO,
            counts: ReuseCounts::default(),
        };
        if let Err(back) = self.helpers[0].jobs.send(Work::Ahead(job)) {
            if let Work::Ahead(job) = back.into_inner() {
                self.shares[1] = job.buf;
            }
            return None;
        }
        self.ahead = Some(AheadState {
            plan,
            chunks,
            cancel,
            lights: 0,
        });
        let current = spare_rx.try_recv().unwrap_or_else(|_| ChunkBounds::with_capacity());
        Some(AheadSink {
            chunks: chunks_tx,
            spare: spare_rx,
            current,
            sent: 0,
        })
    }

    /// `Cull` found its last candidate: the last chunk is sent, the channel
    /// closed, and the helper woken should it be waiting for more.
    pub fn end_ahead(&mut self, mut sink: AheadSink) {
        if !sink.current.spheres.is_empty() {
            sink.send_and_refill(ChunkBounds::default());
        }
        if let Some(a) = &mut self.ahead {
            a.lights = sink.sent;
        }
        drop(sink);
        if let Some(h) = self.helpers.first() {
            h.thread.unpark();
        }
    }

    /// `Cull` ends: `tick` is `VisibleLights`' change tick after it (`None`:
    /// no view), `indexed` whether the indexed path ran, with `candidates` found.
    pub fn end_cull(&mut self, tick: Option<Tick>, indexed: bool, candidates: usize) {
        self.cull_tick = tick.filter(|_| !indexed);
        self.arrays_tick = tick;
        self.rank_tick = None;
        self.cull_candidates = candidates;
        self.reuse_lights = candidates;
    }

    /// `Rank` changed `VisibleLights` from tick `before` to `after`: if
    /// nothing else changed it since the fused `Cull`, the kept lights are
    /// `Cull`'s candidates reordered and some dropped, each with its place
    /// among them (`Candidate::order`).
    pub fn end_rank(&mut self, before: Tick, after: Tick) {
        self.rank_tick = (self.cull_tick == Some(before)).then_some(after);
    }

    /// The kept lights' places among the `sent` candidates `Cull` sent, into
    /// `self.order`, if they are distinct places below `sent` (as `Rank`
    /// leaves them) and at least half of `sent`: `false` otherwise.
    fn reordered(&mut self, kept: &[Candidate], sent: usize) -> bool {
        if kept.len() * 2 < sent {
            return false;
        }
        self.placed.clear();
        self.placed.resize(sent, false);
        self.order.clear();
        for c in kept {
            let i = c.order as usize;
            if i >= sent || std::mem::replace(&mut self.placed[i], true) {
                return false;
            }
            self.order.push(c.order);
        }
        true
    }

    /// Stops the helper's assignment during `Cull` and takes its buffers back.
    fn cancel_ahead(&mut self, a: AheadState) {
        a.cancel.store(true, Ordering::Relaxed);
        self.take_back_ahead();
        if let Some((spare, _)) = &self.spare_chunks {
            while let Ok((_, mut chunk)) = a.chunks.try_recv() {
                chunk.clear();
                let _ = spare.send(chunk);
            }
        }
    }

    /// The caches for this frame's assignment during `Cull`: one per chunk
    /// of last frame's candidates, and one more.
    fn reuse_plan(&mut self, exact: bool) -> ReusePlan {
        if exact != self.reuse_exact {
            self.reuse_exact = exact;
            self.reuse_generation += 1;
        }
        self.reuse_frame = self.reuse_frame.wrapping_add(1);
        let chunks = self.reuse_lights.div_ceil(AHEAD_CHUNK) + 1;
        if self.reuse_caches.len() < chunks {
            // The helpers hand their clones back each frame, so this is the only one.
            match Arc::get_mut(&mut self.reuse_caches) {
                Some(caches) => caches.resize_with(chunks, Default::default),
                None => self.reuse_caches = Arc::new((0..chunks).map(|_| Default::default()).collect()),
            }
        }
        ReusePlan {
            caches: self.reuse_caches.clone(),
            generation: self.reuse_generation,
            frame: self.reuse_frame,
        }
    }

    /// Waits for the helper's assignment during `Cull`: its start delay and
    /// what its chunks took, or `None` where the helper is gone (then
    /// removed; its chunks are lost).
    fn take_back_ahead(&mut self) -> Option<(Duration, ReuseCounts)> {
        match self.helpers.first().map(Helper::wait) {
            Some(Some(Work::Ahead(job))) => {
                self.shares[1] = job.buf;
                Some((job.started, job.counts))
            }
            Some(_) => {
                log::warn!("lantern: a cluster assignment thread stopped; starting another next frame");
                self.helpers.remove(0);
                self.shares[1].clear();
                None
            }
            None => None,
        }
    }

    /// Finishes the assignment `Cull` started: `meanwhile` (the light
    /// array) first, while the helper goes on, then the chunks left, the
    /// helper's share and the join. `None`: the helper is gone, and the
    /// lists are to be built again.
    fn finish_ahead(
        &mut self,
        a: AheadState,
        candidates: &[Candidate],
        reordered: bool,
        out: &mut ClusterLists,
        meanwhile: impl FnOnce(&[Candidate]),
    ) -> Option<AssignSplit> {
        let start = Instant::now();
        // Set again below where these lists can be patched next frame.
        let patch_from = self.patch_base.take();
        meanwhile(candidates);
        let packed = Instant::now();
        let spare = &self.spare_chunks.as_ref().expect("made with the chunks").0;
        let mut reuse = a.plan.take_chunks(&a.chunks, spare, None, &mut self.shares[0]);
        let own_done = Instant::now();
        let (helper_start, helper_reuse) = self.take_back_ahead()?;
        reuse.add(helper_reuse);
        let waited = Instant::now();
        // Where last frame's lists are those of the same places, and every
        // place's runs then are known, the changes make this frame's lists.
        let this = a.plan.reuse.as_ref().map(|p| PatchBase {
            generation: p.generation,
            frame: p.frame,
            lights: a.lights,
            index_base: a.plan.index_base,
        });
        let patchable = match (&this, patch_from) {
            (Some(now), Some(then)) => {
                !reordered
                    && then
                        == PatchBase {
                            frame: now.frame.wrapping_sub(1),
                            ..*now
                        }
                    && reuse.unknown == 0
                    && out.outside.count == 0
                    && out.ranges.len() == a.plan.layout.cluster_count()
                    && reuse.changes as usize <= out.pair_count() / 4
            }
            _ => false,
        };
        let patched = patchable && self.patch(&a, out);
        // Patched, the shares' pairs are not needed.
        if !patched && reordered {
            let assigned = (a.lights, AHEAD_CHUNK, a.plan.runs);
            let base = a.plan.index_base;
            let kept = (&self.order[..], &self.placed[..]);
            cluster::join_shares_permuted(&a.plan.layout, assigned, &mut self.shares[..2], kept, base, out);
        } else if !patched {
            let share = cluster::AssignShare {
                layout: &a.plan.layout,
                bounds: candidates,
                index_base: a.plan.index_base,
                exact: a.plan.exact,
                block: AHEAD_CHUNK,
                runs: a.plan.runs,
                next: &self.next,
            };
            cluster::join_shares(&share, &mut self.shares[..2], out);
        }
        if !reordered {
            self.patch_base = this;
        }
        Some(AssignSplit {
            threads: 2,
            start: Duration::ZERO,
            pack: packed - start,
            share: own_done - packed,
            wait: waited - own_done,
            join: waited.elapsed(),
            helper_start,
            own_blocks: self.shares[0].blocks_claimed(),
            blocks: a.lights.div_ceil(AHEAD_CHUNK),
            ahead: true,
            ahead_reordered: reordered,
            ahead_dropped: false,
            reused: reuse.reused as usize,
            certified: reuse.certified as usize,
            patched,
        })
    }

    /// Last frame's lists `out` patched with this frame's changes
    /// ([`cluster::patch_lists`]): `false`, and `out` untouched, where they do not fit.
    fn patch(&mut self, a: &AheadState, out: &mut ClusterLists) -> bool {
        let Some(plan) = &a.plan.reuse else { return false };
        self.changes.clear();
        for cache in plan.caches.iter().take(a.lights.div_ceil(AHEAD_CHUNK)) {
            let cache = cache.lock().unwrap_or_else(|e| e.into_inner());
            self.changes.extend_from_slice(cache.changes());
        }
        cluster::patch_lists(out, &mut self.changes, &mut self.spare_lists)
    }
}

/// What a frame's lists were made from, for patching them the next frame
/// (see [`AssignScratch::finish_ahead`]): the same caches, places and
/// directional count, on the frame after.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PatchBase {
    generation: u64,
    frame: u32,
    lights: usize,
    index_base: u32,
}

/// The kept lights' lists: share 0 on the calling thread, the others on
/// helpers (started on first use and kept); a share whose helper cannot
/// start or has died runs on the calling thread. The same shares and join
/// as [`cluster::assign_lights_threaded`], so the same lists for every thread count.
///
/// `meanwhile` runs on the calling thread after the helpers got their jobs
/// and before its own share: the helpers claim blocks while it runs, so its
/// cost is spread over the threads. Returns where the time went.
fn assign_with_helpers(
    scratch: &mut AssignScratch,
    layout: &ClusterLayout,
    index_base: u32,
    settings: &LightingSettings,
    out: &mut ClusterLists,
    meanwhile: impl FnOnce(&[Candidate]),
) -> AssignSplit {
    let start = Instant::now();
    let lights = scratch.candidates.len();
    let threads = cluster::assign_thread_count(lights, out.pair_count(), settings.threads);
    scratch.shares.resize_with(threads, Default::default);
    while scratch.helpers.len() < threads - 1 && !scratch.no_more_helpers {
        match Helper::spawn() {
            Some(h) => scratch.helpers.push(h),
            None => scratch.no_more_helpers = true,
        }
    }
    let layout_arc = scratch.shared_layout(layout);
    // The calling thread and the helpers claim blocks from one counter; a
    // helper that cannot take its share (it is gone) leaves the blocks to the others.
    let block = cluster::assign_block(lights, threads);
    let runs = cluster::assign_in_runs(lights, out.pair_count());
    scratch.next.store(0, Ordering::Relaxed);
    let (first, rest) = scratch.shares[..threads].split_at_mut(1);
    let mut sent = vec![false; rest.len()];
    for ((buf, h), sent) in rest.iter_mut().zip(&scratch.helpers).zip(&mut sent) {
        let job = Job {
            layout: layout_arc.clone(),
            candidates: scratch.candidates.clone(),
            next: scratch.next.clone(),
            index_base,
            exact: settings.exact_cells,
            block,
            runs,
            buf: std::mem::take(buf),
            sent: Instant::now(),
            started: Duration::ZERO,
        };
        match h.jobs.send(Work::Share(job)) {
            Ok(()) => *sent = true,
            Err(back) => {
                if let Work::Share(job) = back.into_inner() {
                    *buf = job.buf;
                }
            }
        }
    }
    let handed = Instant::now();
    meanwhile(&scratch.candidates);
    let packed = Instant::now();
    let share = cluster::AssignShare {
        layout,
        bounds: &scratch.candidates,
        index_base,
        exact: settings.exact_cells,
        block,
        runs,
        next: &scratch.next,
    };
    cluster::assign_share(&share, &mut first[0]);
    let own = Instant::now();
    let mut helper_start = Duration::ZERO;
    let (mut lost, mut redo) = (Vec::new(), false);
    for (t, (buf, sent)) in rest.iter_mut().zip(&sent).enumerate() {
        if *sent {
            match scratch.helpers[t].wait() {
                Some(Work::Share(job)) => {
                    helper_start = helper_start.max(job.started);
                    *buf = job.buf;
                    continue;
                }
                // It stopped while it worked: the blocks it claimed are lost with it.
                _ => redo = true,
            }
        }
        if t < scratch.helpers.len() {
            lost.push(t);
        }
        buf.clear();
    }
    if redo {
        // Every block again, on this thread alone.
        rest.iter_mut().for_each(cluster::AssignBuffers::clear);
        scratch.next.store(0, Ordering::Relaxed);
        cluster::assign_share(&share, &mut first[0]);
    }
    for &i in lost.iter().rev() {
        log::warn!("lantern: a cluster assignment thread stopped; starting another next frame");
        scratch.helpers.remove(i);
    }
    let waited = Instant::now();
    cluster::join_shares(&share, &mut scratch.shares[..threads], out);
    AssignSplit {
        threads,
        start: handed - start,
        pack: packed - handed,
        share: own - packed,
        wait: waited - own,
        join: waited.elapsed(),
        helper_start,
        own_blocks: scratch.shares[0].blocks_claimed(),
        blocks: lights.div_ceil(block),
        ahead: false,
        ahead_reordered: false,
        ahead_dropped: false,
        reused: 0,
        certified: 0,
        patched: false,
    }
}

/// `Assign`: build the per-cluster light lists for the kept lights. Light
/// `i` of the kept set is written as index `directional count + i`, its
/// place in the packed array.
pub fn assign_clusters(
    settings: Res<LightingSettings>,
    mut stats: ResMut<LightingStats>,
    mut packed: ResMut<PackedLights>,
    mut visible: ResMut<VisibleLights>,
    mut scratch: ResMut<AssignScratch>,
) {
    let start = Instant::now();
    let scratch = &mut *scratch;
    // Whether the kept lights are `Cull`'s candidates as it left them (`Rank`
    // reordered or dropped none): the condition for assigning during `Cull`.
    let untouched = scratch.cull_tick.take() == Some(visible.last_changed());
    // Whether the candidates, with the records `Cull` wrote in their order,
    // are as either `Cull` path left them: then those records are the kept
    // lights' (else they are put in their order).
    let arrays_in_order = scratch.arrays_tick.take() == Some(visible.last_changed());
    // Or they are `Cull`'s candidates reordered, some dropped, by `Rank` alone.
    let ranked = !untouched && scratch.rank_tick.take() == Some(visible.last_changed());
    let cull_candidates = std::mem::take(&mut scratch.cull_candidates);
    let ahead = scratch.ahead.take();
    scratch.ahead_next = false;
    if visible.reused {
        // The kept lights and the view are last frame's: so are the lists.
        if let Some(a) = ahead {
            scratch.cancel_ahead(a);
        }
        stats.timings.assign_split = AssignSplit::default();
        stats.timings.assign = start.elapsed();
        return;
    }
    let PackedLights {
        view,
        lists,
        lights,
        bounds,
        entities,
        kinds,
        ..
    } = &mut *packed;
    let Some(view) = view else {
        if let Some(a) = ahead {
            scratch.cancel_ahead(a);
        }
        *lists = ClusterLists::default();
        scratch.patch_base = None;
        stats.timings.assign_split = AssignSplit::default();
        return;
    };
    // The candidates go into the shared `Arc` for the shares and come back
    // unchanged below, so `VisibleLights` is not marked changed.
    let visible = visible.bypass_change_detection();
    let base = visible.directional.len() as u32;
    let to_world = view.view_rotation.transpose();
    let directional_entities = &visible.directional_entities;
    // Out of `scratch` while the assignment borrows it, and put back below.
    let mut spare = std::mem::take(&mut scratch.spare_records);
    let spare_records = &mut spare;
    let mut pack = Some(|candidates: &[Candidate]| {
        let arrays = (lights, bounds, entities);
        *kinds = pack::finish_light_arrays(
            directional_entities,
            candidates,
            arrays_in_order,
            to_world,
            arrays,
            spare_records,
        );
    });
    // Finished once, whichever path runs it.
    let mut pack_once = |candidates: &[Candidate]| {
        if let Some(p) = pack.take() {
            p(candidates);
        }
    };
    let mut dropped = false;
    let split = match ahead {
        Some(a)
            if (untouched && a.lights == visible.candidates.len()
                || ranked && a.plan.ends && scratch.reordered(&visible.candidates, a.lights))
                && a.plan.index_base == base
                && a.plan.exact == settings.exact_cells
                && a.plan.layout.same_projection(&view.layout) =>
        {
            scratch.finish_ahead(a, &visible.candidates, !untouched, lists, &mut pack_once)
        }
        Some(a) => {
            scratch.cancel_ahead(a);
            dropped = true;
            None
        }
        None => None,
    };
    let split = split.unwrap_or_else(|| {
        lend_candidates(&mut scratch.candidates, &mut visible.candidates);
        let split = assign_with_helpers(scratch, &view.layout, base, &settings, lists, &mut pack_once);
        return_candidates(&mut scratch.candidates, &mut visible.candidates);
        AssignSplit {
            ahead_dropped: dropped,
            ..split
        }
    });
    scratch.spare_records = spare;
    if !split.ahead || settings.shading == ShadingMode::PerVertex {
        // Lists not made from the caches, or with the outside lights appended.
        scratch.patch_base = None;
    }
    if settings.shading == ShadingMode::PerVertex {
        cluster::append_outside_grid(
            &view.layout,
            &visible.candidates,
            base,
            to_world,
            lists,
            &mut scratch.outside,
        );
    }
    let kept = visible.candidates.len();
    // Next frame's `Cull` assigns as it goes if this frame's kept lights
    // were its candidates, in its order or (recording each light's end) reordered.
    let reorder_next = ranked && kept * 2 >= cull_candidates;
    scratch.ahead_next =
        (untouched || reorder_next) && cluster::assign_thread_count(kept, lists.pair_count(), settings.threads) > 1;
    scratch.ends_next = reorder_next;
    scratch.last_runs = cluster::assign_in_runs(kept, lists.pair_count());
    let n = view.layout.cluster_count();
    stats.clusters = n;
    stats.cluster_light_pairs = lists.pair_count();
    stats.max_lights_per_cluster = lists.max_count();
    stats.mean_lights_per_cluster = lists.pair_count() as f32 / n as f32;
    stats.timings.assign_split = split;
    stats.timings.assign = start.elapsed();
}

/// Moves `candidates` into `shared` (swapping the two `Vec`s; `shared` is
/// left holding an empty one with last frame's capacity).
fn lend_candidates(shared: &mut Arc<Vec<Candidate>>, candidates: &mut Vec<Candidate>) {
    if Arc::get_mut(shared).is_none() {
        // A helper that stopped still holds last frame's clone: start afresh.
        *shared = Arc::default();
    }
    let inner = Arc::get_mut(shared).expect("no other clone of the candidates");
    inner.clear();
    std::mem::swap(inner, candidates);
}

/// Moves the candidates back out of `shared` after the shares. Every helper
/// has handed its clone back by now; should one still hold it, the
/// candidates are copied out, so none is lost.
fn return_candidates(shared: &mut Arc<Vec<Candidate>>, candidates: &mut Vec<Candidate>) {
    match Arc::get_mut(shared) {
        Some(inner) => std::mem::swap(inner, candidates),
        None => {
            candidates.clear();
            candidates.extend_from_slice(shared);
            *shared = Arc::default();
        }
    }
}

impl HasBound for Candidate {
    #[inline(always)]
    fn bound(&self) -> &LightBound {
        &self.bound
    }
}
