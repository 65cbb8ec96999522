//! Paints `assets/backdrop.png`, the default picture of `scene.background.kind = "image"`: a
//! landscape (sky with clouds, three ranges of hills fading with distance, a tree line, a field),
//! made from seeded value noise so that the shipped file can be regenerated bit for bit.
//!
//! `cargo run --release -p sim --example make_backdrop [-- OUT.png]`

use image::{Rgb, RgbImage};

fn hash(seed: u64, i: i64, j: i64) -> f64 {
    let mut x = seed
        ^ (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    x = x.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    x ^= x >> 33;
    (x >> 11) as f64 / (1u64 << 53) as f64
}

fn noise(seed: u64, x: f64, y: f64) -> f64 {
    let (xi, yi) = (x.floor(), y.floor());
    let (fx, fy) = (x - xi, y - yi);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (i, j) = (xi as i64, yi as i64);
    let top = hash(seed, i, j) + sx * (hash(seed, i + 1, j) - hash(seed, i, j));
    let bot = hash(seed, i, j + 1) + sx * (hash(seed, i + 1, j + 1) - hash(seed, i, j + 1));
    top + sy * (bot - top)
}

fn fbm(seed: u64, x: f64, y: f64, octaves: u32) -> f64 {
    let (mut s, mut a, mut n, mut f) = (0.0, 1.0, 0.0, 1.0);
    for o in 0..octaves {
        s += a * noise(seed + o as u64, x * f, y * f);
        n += a;
        a *= 0.5;
        f *= 2.0;
    }
    s / n
}

fn mix(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "assets/backdrop.png".into());
    let (w, h) = (1024u32, 512u32);
    // At infinity the horizon is at zero elevation: the middle row of the picture.
    let horizon = 0.5 * h as f64;
    let img = RgbImage::from_fn(w, h, |i, j| {
        let (x, y) = (i as f64 / w as f64, j as f64);
        // Sky: deeper blue upward, clouds from noise.
        let up = (1.0 - y / horizon).clamp(0.0, 1.0);
        let mut c = mix([200.0, 218.0, 235.0], [95.0, 140.0, 205.0], up.powf(0.7));
        let cloud = (fbm(1, x * 9.0, y / 40.0, 5) - 0.5).max(0.0) * 3.0 * up.sqrt();
        c = mix(c, [248.0, 248.0, 250.0], cloud);
        // Hills, far to near: higher ridges, more haze on the far ones.
        let ranges = [
            (0.12, 70.0, [125.0, 145.0, 170.0], 2.5),
            (0.05, 45.0, [85.0, 115.0, 100.0], 5.0),
            (0.0, 22.0, [60.0, 95.0, 55.0], 10.0),
        ];
        for (k, (lift, amp, colour, freq)) in ranges.iter().enumerate() {
            let ridge = horizon - lift * h as f64 - amp * fbm(10 + k as u64, x * freq, 0.5, 4);
            // Partial coverage of the ridge pixel: no staircase when the picture is magnified.
            let cover = (y + 0.5 - ridge).clamp(0.0, 1.0);
            if cover > 0.0 {
                let shade = 0.9 + 0.2 * fbm(20 + k as u64, x * 40.0, y / 6.0, 3);
                c = mix(c, colour.map(|v| v * shade), cover);
            }
        }
        // Tree line just above the field, then the field with furrows.
        let trees = horizon - 6.0 - 10.0 * fbm(30, x * 80.0, 0.0, 3);
        let cover = (y + 0.5 - trees).clamp(0.0, 1.0);
        if cover > 0.0 && y < horizon {
            let leaves = mix(
                [40.0, 70.0, 38.0],
                [30.0, 55.0, 30.0],
                fbm(31, x * 200.0, y / 3.0, 2),
            );
            c = mix(c, leaves, cover);
        }
        if y >= horizon {
            let near = (y - horizon) / (h as f64 - horizon);
            let furrow = 0.5 + 0.5 * ((x - 0.5) * 120.0 / (0.15 + near)).sin();
            let base = mix([150.0, 160.0, 90.0], [110.0, 140.0, 60.0], near);
            // Furrows fade toward the horizon, where they would be finer than a pixel.
            let contrast = 0.14 * near.powf(1.5);
            let grain = 0.9 + 0.2 * fbm(40, x * 60.0, y / 8.0, 3);
            c = base.map(|v| v * (1.0 - contrast + contrast * furrow) * grain);
        }
        Rgb(c.map(|v| v.round().clamp(0.0, 255.0) as u8))
    });
    img.save(&out)?;
    println!("wrote {out} ({w}x{h})");
    Ok(())
}
