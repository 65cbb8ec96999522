//! The animation's fixed 256-entry palette and its quantiser: a 6x6x6 colour cube (levels 0,
//! 51, ..., 255), 39 extra greys between the cube's greys, and one transparent entry. Every
//! pixel maps to its nearest entry (squared RGB distance, no dithering: dithering would make
//! the GIF several times larger), so the bytes depend on the image alone, and the overlay
//! colours, all cube corners or cube points, are drawn exactly.

/// Entries of the cube (`index = 36 r + 6 g + b`, levels 0..=5).
pub const CUBE: usize = 216;
/// Extra greys after the cube.
pub const GREYS: usize = 39;
/// Index of the transparent entry (pixels unchanged since the previous animation frame).
pub const TRANSPARENT: u8 = 255;

/// Palette index of the cube colour with levels `(r, g, b)`, each `0..=5` (`level * 51`).
pub const fn cube(r: u8, g: u8, b: u8) -> u8 {
    36 * r + 6 * g + b
}

/// Grey `k` of the extra greys, `1..=39`: `round(255 k / 40)`.
fn grey_level(k: u32) -> u32 {
    (255 * k + 20) / 40
}

/// The palette as `r, g, b` bytes, 256 entries.
pub fn rgb_table() -> Vec<u8> {
    let mut t = Vec::with_capacity(256 * 3);
    for i in 0..CUBE as u32 {
        for level in [i / 36, (i / 6) % 6, i % 6] {
            t.push((level * 51) as u8);
        }
    }
    for k in 1..=GREYS as u32 {
        let v = grey_level(k) as u8;
        t.extend([v, v, v]);
    }
    t.extend([0, 0, 0]);
    debug_assert_eq!(t.len(), 256 * 3);
    t
}

/// Nearest palette entry of an RGB colour (ties go to the cube).
pub fn index(rgb: [u8; 3]) -> u8 {
    let [r, g, b] = rgb.map(u32::from);
    let level = |c: u32| (c * 5 + 127) / 255;
    let (lr, lg, lb) = (level(r), level(g), level(b));
    let d = |c: u32, v: u32| (c as i32 - v as i32).pow(2) as u32;
    let cube_err = d(r, lr * 51) + d(g, lg * 51) + d(b, lb * 51);
    let cube_index = (36 * lr + 6 * lg + lb) as u8;
    // The grey nearest the mean is the best grey for a squared distance; the levels are
    // rounded to integers, so both neighbours of the mean are tried.
    let below = ((r + g + b) * 40 / 765).clamp(1, GREYS as u32);
    let (k, grey_err) = [below, (below + 1).min(GREYS as u32)]
        .map(|k| {
            let v = grey_level(k);
            (k, d(r, v) + d(g, v) + d(b, v))
        })
        .into_iter()
        .min_by_key(|&(_, e)| e)
        .expect("two candidates");
    if grey_err < cube_err {
        (CUBE as u32 + k - 1) as u8
    } else {
        cube_index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_colours_map_to_themselves_and_greys_to_greys() {
        let table = rgb_table();
        for i in 0..CUBE + GREYS {
            let c = [table[3 * i], table[3 * i + 1], table[3 * i + 2]];
            let j = index(c) as usize;
            let back = [table[3 * j], table[3 * j + 1], table[3 * j + 2]];
            assert_eq!(back, c, "entry {i} maps to {j}");
        }
        assert_eq!(index([255, 0, 255]), cube(5, 0, 5));
        assert_eq!(index([0, 255, 0]), cube(0, 5, 0));
        assert_eq!(index([128, 128, 128]), (CUBE + 19) as u8); // 255 * 20 / 40 = 127.5 -> 128
    }

    #[test]
    fn the_nearest_entry_is_chosen() {
        let table = rgb_table();
        let dist = |i: usize, c: [u8; 3]| -> i32 {
            (0..3)
                .map(|k| (i32::from(table[3 * i + k]) - i32::from(c[k])).pow(2))
                .sum()
        };
        // A coarse sweep of the RGB cube: the chosen entry is as near as any (the cube's
        // per-axis rounding is exact for a separable distance, the grey is the best grey).
        for r in (0..=255u8).step_by(17) {
            for g in (0..=255u8).step_by(15) {
                for b in (0..=255u8).step_by(13) {
                    let c = [r, g, b];
                    let best = (0..CUBE + GREYS).map(|i| dist(i, c)).min().unwrap();
                    let got = dist(index(c) as usize, c);
                    assert!(got <= best, "{c:?}: {got} vs best {best}");
                }
            }
        }
    }
}
