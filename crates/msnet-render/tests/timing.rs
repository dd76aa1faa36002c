//! How a render's wall time is accounted for among its terms and its frames' own work.

mod common;

use msnet_render::{Method, MsSource, RenderScene, TERMS};

/// The fast method's time is accounted for: the terms' times and the frames' own work (light paths, film) add
/// up to the wall time, and the frames' work, VRLs' light paths included, is measured, not zero.
#[test]
fn the_terms_times_and_the_frames_work_add_up_to_the_wall_time() {
    let s = RenderScene::new(&common::fixture("thick-sphere", 8));
    let acc = common::run(&s, Method::Fast, &TERMS, 4, &MsSource::VrlAllOrders, 1);
    let terms: f64 = acc.term_seconds.values().sum();
    assert!(acc.frame_seconds > 0.0 && acc.frame_seconds < acc.wall_time_s);
    assert!(
        (terms + acc.frame_seconds - acc.wall_time_s).abs() < 1e-9 * acc.wall_time_s,
        "terms {terms} + frames {} against the wall time {}",
        acc.frame_seconds,
        acc.wall_time_s
    );
}
