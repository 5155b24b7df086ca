//! After warm-up, processing a frame allocates nothing (section 3.2's reusable
//! buffers), and neither does encoding its detections for the standard output: an
//! allocator that counts proves it.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::{Match, table};
use ipc_types::DetectionFrame;
use vision::ssl_output::Encoder;
use vision::{TableKind, Vision, VisionConfig};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed on as it is.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn processing_allocates_nothing_after_warm_up() {
    let mut game = Match::new(601);
    let renderer = game.renderer(1000.0, 601);
    let mut vision = Vision::new(
        &VisionConfig::default(),
        table(TableKind::Rgb).clone(),
        vec![game.camera.clone()],
        game.patterns.clone(),
        game.robot_model(),
        game.field(),
    )
    .expect("valid setup");
    let frames: Vec<_> = (0..12)
        .map(|i| {
            game.play(10);
            game.render(&renderer, i)
        })
        .collect();
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    let mut encoder = Encoder::new();
    let mut bytes = 0;
    // Warm up on every frame once, so buffers reach their size.
    for (i, frame) in frames.iter().enumerate() {
        vision
            .process(frame, i as u64 * 16_666_667, &mut out)
            .expect("valid");
        bytes += encoder.detection(&out, i as u32, 1.0, 1.0).len();
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for (i, frame) in frames.iter().enumerate().skip(4) {
        vision
            .process(frame, (i as u64 + 20) * 16_666_667, &mut out)
            .expect("valid");
        bytes += encoder.detection(&out, i as u32, 1.0, 1.0).len();
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(out.yellow_count + out.blue_count > 0 && bytes > 0);
    assert_eq!(after - before, 0, "allocations while processing");
}
