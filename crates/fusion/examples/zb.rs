use std::time::Instant;
use ::fusion::{Camera, Frame, Fuser, FusionOptions, ImageView, Intrinsics};
use nalgebra::{Matrix3, Vector3};
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
fn main() {
    let n = 1000usize;
    let pts: Vec<[f64; 3]> = (0..n * n).map(|i| [(i % n) as f64 * 0.04 - 20.0, (i / n) as f64 * 0.04 - 20.0, 0.0]).collect();
    let (t, c0) = (Instant::now(), cpu());
    let mut fu = Fuser::new(&pts, Some(&vec![[0.0, 0.0, 1.0]; n * n]), None, FusionOptions::default()).unwrap();
    println!("setup {:?} cpu {:.2}s", t.elapsed(), cpu() - c0);
    let data = vec![5.0f32; 640 * 512];
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    let frames: Vec<Frame> = (0..8).map(|k| {
        let c = Vector3::new(k as f64 * 0.5, 0.0, 60.0);
        Frame { camera: Camera::new(Intrinsics::pinhole(640, 512, 1090.0), r, -(r * c)).unwrap(), image: ImageView { width: 640, height: 512, data: &data } }
    }).collect();
    for _ in 0..3 {
        let (t, c0) = (Instant::now(), cpu());
        let c = fu.add_frames(&frames).unwrap();
        let dt = t.elapsed().as_secs_f64();
        let dc = cpu() - c0;
        println!("8 frames {:.3}s  {:.3e} pairs/s, cpu {:.2}s → {:.3e} pairs per cpu-second, obs {}", dt, (n * n * 8) as f64 / dt, dc, (n * n * 8) as f64 / dc, c.iter().sum::<u64>());
    }
}
