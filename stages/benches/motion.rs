//! Throughput of BVH parsing and exponential-map conversion on real mocap
//! (the ZEGGS fixture: 2065 frames at 30 fps, 75 joints), one core.
//! Run with `make bench` or `cargo bench -p gesture-stages --bench motion`.
//! Counters are joint-frames: frames x joints read (parse) or converted.

use divan::Bencher;
use divan::counter::ItemsCount;
use gesture_formats::bvh::{self, Bvh};
use gesture_motion::geometry::fk::rotation_channels;
use gesture_motion::motion::{self, forward};

fn main() {
    divan::main();
}

fn zeggs() -> Option<String> {
    let p = gesture_test_support::fixture("bench motion", "zeggs-067/067_Speech_2_x_1_0.bvh")?;
    Some(std::fs::read_to_string(p).expect("readable fixture"))
}

/// Every joint with three rotation channels, the root's children included.
fn all_joints(b: &Bvh) -> Vec<String> {
    b.joints
        .iter()
        .filter(|j| rotation_channels(j).len() == 3)
        .map(|j| j.name.clone())
        .collect()
}

/// Reference: split the file into whitespace tokens and parse every number
/// as f32, the floor for any BVH reader.
#[divan::bench(sample_count = 20)]
fn reference_tokenise_and_parse_floats(bencher: Bencher) {
    let Some(text) = zeggs() else { return };
    let b = bvh::parse(&text).unwrap();
    bencher
        .counter(ItemsCount::new(b.num_frames() * b.joints.len()))
        .bench(|| {
            divan::black_box(&text)
                .split_whitespace()
                .filter_map(|t| t.parse::<f32>().ok())
                .count()
        });
}

#[divan::bench(sample_count = 20)]
fn parse(bencher: Bencher) {
    let Some(text) = zeggs() else { return };
    let b = bvh::parse(&text).unwrap();
    bencher
        .counter(ItemsCount::new(b.num_frames() * b.joints.len()))
        .bench(|| bvh::parse(divan::black_box(&text)).unwrap());
}

#[divan::bench(sample_count = 20)]
fn expmaps_at_source_rate(bencher: Bencher) {
    let Some(text) = zeggs() else { return };
    let b = bvh::parse(&text).unwrap();
    let joints = motion::select_joints(&b, &all_joints(&b)).unwrap();
    let frames = forward::grid_frames(&b, b.fps());
    bencher
        .counter(ItemsCount::new(frames * joints.len()))
        .bench(|| forward::sample_on_grid(&b, &joints, b.fps(), frames));
}

#[divan::bench(sample_count = 20)]
fn parse_and_expmaps_of_every_joint(bencher: Bencher) {
    let Some(text) = zeggs() else { return };
    let b = bvh::parse(&text).unwrap();
    let names = all_joints(&b);
    bencher
        .counter(ItemsCount::new(b.num_frames() * names.len()))
        .bench(|| {
            let b = bvh::parse(divan::black_box(&text)).unwrap();
            let joints = motion::select_joints(&b, &names).unwrap();
            forward::sample_on_grid(&b, &joints, b.fps(), forward::grid_frames(&b, b.fps()))
        });
}

#[divan::bench(sample_count = 20)]
fn parse_and_paper_features_at_20_fps(bencher: Bencher) {
    let Some(text) = zeggs() else { return };
    let names: Vec<String> = motion::PAPER_JOINTS.map(String::from).to_vec();
    let b = bvh::parse(&text).unwrap();
    bencher.counter(ItemsCount::new(b.num_frames())).bench(|| {
        let b = bvh::parse(divan::black_box(&text)).unwrap();
        let joints = motion::select_joints(&b, &names).unwrap();
        forward::sample_on_grid(&b, &joints, 20.0, forward::grid_frames(&b, 20.0))
    });
}
