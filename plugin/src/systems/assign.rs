//! `LanternSystems::Assign`: the per-cluster light lists of the kept lights
//! ([`cluster::assign_lights_threaded`]'s shares, on helper threads kept
//! between frames), the light array ([`pack::pack_light_arrays`], on the
//! calling thread while the helpers start) and, for per-vertex shading, the
//! outside lights in their world-space grid ([`cluster::append_outside_grid`]). Input: the ranked
//! [`VisibleLights`] and the view's cluster grid; output: [`PackedLights::lists`],
//! `lights`, `bounds`, `entities` and `kinds`.

use super::{Candidate, PackedLights, VisibleLights, pack};
use crate::cluster::{self, ClusterLayout, ClusterLists, HasBound, LightBound};
use crate::settings::{AssignSplit, LightingSettings, LightingStats, ShadingMode};
use bevy_ecs::prelude::*;
use crossbeam::channel::{Receiver, Sender, TryRecvError};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Scratch buffers for [`assign_clusters`], kept between frames, and its helper threads.
#[derive(Default)]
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
    jobs: Sender<Job>,
    /// The finished share, with the job's `Arc`s handed back so the
    /// candidates can go back to [`VisibleLights`] once every helper is done with them.
    done: Receiver<Job>,
}

impl Helper {
    fn spawn() -> Option<Self> {
        let (jobs, job_rx) = crossbeam::channel::bounded::<Job>(1);
        let (done_tx, done) = crossbeam::channel::bounded::<Job>(1);
        let spawned = std::thread::Builder::new()
            .name("lantern-assign".into())
            .spawn(move || {
                for mut job in job_rx {
                    job.started = job.sent.elapsed();
                    let mut buf = std::mem::take(&mut job.buf);
                    cluster::assign_share(&job.share(), &mut buf);
                    job.buf = buf;
                    if done_tx.send(job).is_err() {
                        return;
                    }
                }
            });
        match spawned {
            Ok(_) => Some(Self { jobs, done }),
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
    fn wait(&self) -> Option<Job> {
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
    let layout_arc = match &scratch.layout {
        Some(l) if l.same_projection(layout) => l.clone(),
        _ => {
            let l = Arc::new(layout.clone());
            scratch.layout = Some(l.clone());
            l
        }
    };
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
        match h.jobs.send(job) {
            Ok(()) => *sent = true,
            Err(back) => *buf = back.into_inner().buf,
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
                Some(job) => {
                    helper_start = helper_start.max(job.started);
                    *buf = job.buf;
                    continue;
                }
                // It stopped while it worked: the blocks it claimed are lost with it.
                None => redo = true,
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
    mut scratch: Local<AssignScratch>,
) {
    let start = Instant::now();
    if visible.reused {
        // The kept lights and the view are last frame's: so are the lists.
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
        *lists = ClusterLists::default();
        stats.timings.assign_split = AssignSplit::default();
        return;
    };
    let scratch = &mut *scratch;
    // The candidates go into the shared `Arc` for the shares and come back
    // unchanged below, so `VisibleLights` is not marked changed.
    let visible = visible.bypass_change_detection();
    lend_candidates(&mut scratch.candidates, &mut visible.candidates);
    let base = visible.directional.len() as u32;
    let to_world = view.view_rotation.transpose();
    let (directional, directional_entities) = (&visible.directional, &visible.directional_entities);
    let split = assign_with_helpers(scratch, &view.layout, base, &settings, lists, |candidates| {
        *kinds = pack::pack_light_arrays(
            directional,
            directional_entities,
            candidates,
            to_world,
            (lights, bounds, entities),
        );
    });
    if settings.shading == ShadingMode::PerVertex {
        cluster::append_outside_grid(
            &view.layout,
            &scratch.candidates,
            base,
            to_world,
            lists,
            &mut scratch.outside,
        );
    }
    return_candidates(&mut scratch.candidates, &mut visible.candidates);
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
