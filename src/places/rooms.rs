//! Rooms of a map: its free space cut at doorways, each piece a room.
//!
//! A doorway is a gap in a wall: along a scan line in one of the map's dominant orientations,
//! a run of free pixels no longer than a door, between two runs of wall, at least one of them
//! a wall along the line for a door jamb's length. A run counts as wall along the line while
//! free space lies across it within a wall's thickness; the unexplored space outside a
//! building, or the far side of a corridor, does not (free space is not that near across it),
//! so neither closes a corridor. Every such gap is closed; the free space left falls into
//! 4-connected pieces, as ground-truth segmentations draw them, and each piece large enough
//! is a room. The gaps at least a door wide are its doors. Rooms then take in the furniture
//! and clutter standing in them, up to a short distance from their free floor, and a room
//! behind no door that another, larger room mostly surrounds (floor a desk's outline closes
//! in) joins that room.

use crate::grid::{exterior_mask, OccupancyGrid};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

mod gaps;
mod raster;

use gaps::{scan, Gap};
pub use raster::components;
use raster::{label_components, neighbours4, outline, simplify};

/// What describes a site's rooms and doors; a rule file states these
/// (docs/rule-language.md), since they differ from one building to another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomSpec {
    /// Gaps in a wall at least this wide (m) are doors; narrower ones are closed as wall.
    pub door_width_min: f64,
    /// Gaps in a wall wider than this (m) are openings between parts of one room.
    pub door_width_max: f64,
    /// A door's jamb: the wall on at least one side of a gap runs along it this far (m).
    pub door_jamb_min: f64,
    /// Walls are at most this thick (m).
    pub wall_thickness_max: f64,
    /// Pieces of free space smaller than this (m²) are specks, not rooms: they join the room
    /// they touch through a closed gap, if any.
    pub room_min_area: f64,
    /// A room whose faces make a hallway but with fewer doors than this is a room.
    pub hallway_doors_min: Option<usize>,
    /// A room with at least this many doors is a hallway, whatever its faces make.
    pub hallway_doors: Option<usize>,
}

/// Parameters of the room stage that are not a property of the site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoomParams {
    /// Rooms take in the pixels that are not free floor (furniture, clutter) up to this far
    /// (m) from their floor, except the unexplored space outside the building.
    pub grow_m: f64,
    /// Outlines are simplified to within this many pixels.
    pub outline_tolerance_px: f64,
    /// A room behind no door that meets one larger room along at least this share of its
    /// outline lies inside it (floor a desk's outline closes in) and joins it; above 0.5 so
    /// that only one room can hold so much of an outline, above 1 to join none.
    pub enclosed_share: f64,
}

impl Default for RoomParams {
    fn default() -> Self {
        Self { grow_m: 0.5, outline_tolerance_px: 1.0, enclosed_share: 0.6 }
    }
}

/// One room's geometry: grid-frame coordinates (pixels, y up).
#[derive(Debug, Clone, PartialEq)]
pub struct RoomShape {
    pub pixels: usize,
    pub area_m2: f64,
    pub centroid: [f64; 2],
    /// The outer outline, counter-clockwise, not closed; a room enclosed by another is not
    /// cut out of it (no holes).
    pub outline: Vec<[f64; 2]>,
}

/// A doorway between two rooms.
#[derive(Debug, Clone, PartialEq)]
pub struct Door {
    /// The rooms it joins, by index, the smaller first.
    pub rooms: [usize; 2],
    /// The median width of its gaps (m).
    pub width_m: f64,
    /// The ends of its middle gap, grid frame.
    pub ends: [[f64; 2]; 2],
}

/// The rooms of a map.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    pub width: usize,
    pub height: usize,
    /// Per pixel, row-major from the top: 0 no room, k + 1 room k.
    pub raster: Vec<u32>,
    pub rooms: Vec<RoomShape>,
    pub doors: Vec<Door>,
}

/// The rooms of `grid`, whose dominant orientations are `angles` (grid frame, radians).
pub fn segment(grid: &OccupancyGrid, angles: &[f64], spec: &RoomSpec, p: &RoomParams) -> Segmentation {
    let (w, h) = (grid.width(), grid.height());
    let res = grid.frame().resolution;
    let is_free: Vec<bool> = grid.cells().iter().copied().map(crate::grid::is_free).collect();
    let mut barrier = vec![false; w * h];
    let mut gaps = Vec::new();
    for t in door_directions(angles) {
        gaps.extend(scan(grid, &is_free, t, spec, &mut barrier));
    }
    let open: Vec<bool> = is_free.iter().zip(&barrier).map(|(&f, &b)| f && !b).collect();
    let (mut raster, count) = floors(&open, w, h, spec.room_min_area / (res * res));
    // rooms take in what stands on their floor (furniture, clutter) and the closed gaps as
    // far as `grow_m` from it, and the specks they reach so
    let reach = (p.grow_m / res).round().max(0.0) as u32;
    grow(&mut raster, &is_free, &barrier, &exterior_mask(grid), reach, w, h);
    let mut doors = doors(&gaps, &raster, &is_free, &barrier, w, h);
    let count = absorb_enclosed(&mut raster, &mut doors, count as usize, w, p.enclosed_share) as u32;
    let rooms = shapes(&raster, count, w, h, res, p.outline_tolerance_px);
    Segmentation { width: w, height: h, raster, rooms, doors }
}

/// The directions doors are looked for across: every dominant orientation, and square to
/// it, as doors are in walls of either direction (the grid's axes where there is none).
fn door_directions(angles: &[f64]) -> Vec<f64> {
    let mut dirs: Vec<f64> = Vec::new();
    for &a in angles {
        for t in [a, a + std::f64::consts::FRAC_PI_2] {
            let t = crate::grid::fold_half_turn(t);
            if !dirs.iter().any(|&d| crate::grid::fold_half_turn(d - t).abs() < 1f64.to_radians()) {
                dirs.push(t);
            }
        }
    }
    if dirs.is_empty() {
        dirs = vec![0.0, -std::f64::consts::FRAC_PI_2];
    }
    dirs
}

/// The rooms' floors: the pieces of `open` floor of at least `min_pixels`, numbered from 1 in
/// raster order (0 elsewhere), and how many there are.
fn floors(open: &[bool], w: usize, h: usize, min_pixels: f64) -> (Vec<u32>, u32) {
    let (pieces, sizes) = components(open, w, h);
    // rooms renumbered from 0 in raster order, specks dropped
    let mut room_of = vec![u32::MAX; sizes.len() + 1];
    let mut count = 0u32;
    for (k, &n) in sizes.iter().enumerate() {
        if n as f64 >= min_pixels {
            room_of[k + 1] = count;
            count += 1;
        }
    }
    let floor: Vec<u32> = pieces
        .iter()
        .map(|&l| if l == 0 || room_of[l as usize] == u32::MAX { 0 } else { room_of[l as usize] + 1 })
        .collect();
    (floor, count)
}

/// Grows the rooms of `raster` over what is not open floor up to `reach` pixels from it, and
/// over the specks they reach so (never into the exterior): a 0-1 breadth-first search whose
/// cost is the pixels crossed that are not open floor.
fn grow(raster: &mut [u32], is_free: &[bool], barrier: &[bool], exterior: &[bool], reach: u32, w: usize, h: usize) {
    let mut dist = vec![u32::MAX; w * h];
    let mut queue: VecDeque<usize> = (0..w * h).filter(|&i| raster[i] != 0).collect();
    for &i in &queue {
        dist[i] = 0;
    }
    while let Some(i) = queue.pop_front() {
        for j in neighbours4(i, w, h) {
            // a speck's floor is free to cross; a closed gap costs a pixel like furniture, so
            // the rooms on its two sides share it rather than the first flooding it
            let cost = u32::from(!is_free[j] || barrier[j]);
            if raster[j] != 0 || !is_free[j] && exterior[j] || dist[i] + cost > reach {
                continue;
            }
            dist[j] = dist[i] + cost;
            raster[j] = raster[i];
            if cost == 0 {
                queue.push_front(j);
            } else {
                queue.push_back(j);
            }
        }
    }
}

/// The doors: the door-wide `gaps`, grouped where they touch, each group between the two
/// rooms of `raster` it touches most (none where it touches fewer), as wide as its median
/// gap.
fn doors(gaps: &[Gap], raster: &[u32], is_free: &[bool], barrier: &[bool], w: usize, h: usize) -> Vec<Door> {
    let mut door_px = vec![false; w * h];
    for g in gaps {
        for &i in &g.pixels {
            door_px[i] = true;
        }
    }
    let (group, sizes) = label_components(&door_px, w, h, true);
    let mut groups: Vec<Vec<usize>> = sizes.iter().map(|&n| Vec::with_capacity(n)).collect();
    for (i, &g) in group.iter().enumerate().filter(|x| *x.1 != 0) {
        groups[g as usize - 1].push(i);
    }
    let mut group_gaps: Vec<Vec<&Gap>> = vec![Vec::new(); groups.len()];
    for g in gaps {
        group_gaps[group[g.pixels[0]] as usize - 1].push(g);
    }
    let to_grid = |i: usize| pixel_centre(i, w, h);
    let mut doors = Vec::new();
    for (members, gs) in groups.iter().zip(&mut group_gaps) {
        let mut touch: Vec<(u32, usize)> = Vec::new();
        for &i in members {
            for j in neighbours4(i, w, h) {
                let l = raster[j];
                if l != 0 && is_free[j] && !barrier[j] {
                    match touch.iter_mut().find(|t| t.0 == l) {
                        Some(t) => t.1 += 1,
                        None => touch.push((l, 1)),
                    }
                }
            }
        }
        if touch.len() < 2 {
            continue;
        }
        touch.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let (a, b) = ((touch[0].0 - 1) as usize, (touch[1].0 - 1) as usize);
        gs.sort_by(|x, y| x.length_m.total_cmp(&y.length_m).then(x.pixels[0].cmp(&y.pixels[0])));
        let mid = gs[gs.len() / 2];
        let ends = [to_grid(mid.pixels[0]), to_grid(*mid.pixels.last().expect("a gap has pixels"))];
        doors.push(Door { rooms: [a.min(b), a.max(b)], width_m: mid.length_m, ends });
    }
    doors
}

/// The centre of pixel `i` of a raster `w` × `h` (rows from the top) in the grid frame (y up).
fn pixel_centre(i: usize, w: usize, h: usize) -> [f64; 2] {
    [(i % w) as f64 + 0.5, (h - 1 - i / w) as f64 + 0.5]
}

/// The shapes of the `count` rooms of `raster`: pixels, area, centroid and simplified
/// outline (within `tolerance_px`).
fn shapes(raster: &[u32], count: u32, w: usize, h: usize, res: f64, tolerance_px: f64) -> Vec<RoomShape> {
    let to_grid = |i: usize| pixel_centre(i, w, h);
    let mut first = vec![usize::MAX; count as usize];
    let mut sum = vec![[0.0f64; 3]; count as usize];
    for (i, &l) in raster.iter().enumerate() {
        if l != 0 {
            let k = l as usize - 1;
            first[k] = first[k].min(i);
            let g = to_grid(i);
            sum[k][0] += g[0];
            sum[k][1] += g[1];
            sum[k][2] += 1.0;
        }
    }
    (0..count as usize)
        .map(|k| {
            let ring = outline(raster, w, h, k as u32 + 1, first[k]);
            // image corners to the grid frame (y up) reverses the turning: counter-clockwise
            let ring: Vec<[f64; 2]> = ring.iter().rev().map(|q| [q[0] as f64, (h as i64 - q[1]) as f64]).collect();
            RoomShape {
                pixels: sum[k][2] as usize,
                area_m2: sum[k][2] * res * res,
                centroid: [sum[k][0] / sum[k][2], sum[k][1] / sum[k][2]],
                outline: simplify(&ring, tolerance_px),
            }
        })
        .collect()
}

/// Joins each room behind no door that meets one larger room along at least `share` of its
/// outline (the rooms meet where both grew into what parts them) to that room: floor a desk's
/// or a cupboard's outline closes in, not a room of its own. The rooms left keep their order,
/// renumbered from 0, the doors with them; returns the number of rooms left.
fn absorb_enclosed(raster: &mut [u32], doors: &mut [Door], count: usize, w: usize, share: f64) -> usize {
    let mut size = vec![0usize; count];
    // per room, the pixel sides on its outline, and those it shares with each other room
    let mut outline = vec![0usize; count];
    let mut shared: Vec<Vec<(usize, usize)>> = vec![Vec::new(); count];
    let h = raster.len() / w.max(1);
    for (i, &l) in raster.iter().enumerate() {
        if l == 0 {
            continue;
        }
        let a = l as usize - 1;
        size[a] += 1;
        let mut sides = 0;
        for j in neighbours4(i, w, h) {
            sides += 1;
            let m = raster[j];
            if m == l {
                continue;
            }
            outline[a] += 1;
            if m != 0 {
                let b = m as usize - 1;
                match shared[a].iter_mut().find(|x| x.0 == b) {
                    Some(x) => x.1 += 1,
                    None => shared[a].push((b, 1)),
                }
            }
        }
        // sides on the map's border are outline too
        outline[a] += 4 - sides;
    }
    let mut has_door = vec![false; count];
    for d in doors.iter() {
        has_door[d.rooms[0]] = true;
        has_door[d.rooms[1]] = true;
    }
    let direct: Vec<usize> = (0..count)
        .map(|r| {
            // the neighbour sharing most of the outline (the first met of equals)
            let most = shared[r].iter().min_by_key(|x| std::cmp::Reverse(x.1));
            let enclosing = most.filter(|&&(s, n)| n as f64 >= share * outline[r] as f64 && size[s] > size[r]);
            match enclosing {
                Some(&(s, _)) if !has_door[r] => s,
                _ => r,
            }
        })
        .collect();
    // hosts are larger than what they take in, so following them ends
    let host: Vec<usize> = (0..count)
        .map(|mut r| {
            while direct[r] != r {
                r = direct[r];
            }
            r
        })
        .collect();
    // the rooms left keep their order
    let mut number = vec![u32::MAX; count];
    let mut next = 0u32;
    for r in (0..count).filter(|&r| host[r] == r) {
        number[r] = next;
        next += 1;
    }
    for l in raster.iter_mut().filter(|l| **l != 0) {
        *l = number[host[*l as usize - 1]] + 1;
    }
    for d in doors.iter_mut() {
        let (a, b) = (number[host[d.rooms[0]]] as usize, number[host[d.rooms[1]]] as usize);
        d.rooms = [a.min(b), a.max(b)];
    }
    next as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{MapFrame, FREE, OCCUPIED, UNKNOWN};

    const SPEC: RoomSpec = RoomSpec {
        door_width_min: 0.5,
        door_width_max: 1.2,
        door_jamb_min: 0.3,
        wall_thickness_max: 0.4,
        room_min_area: 1.0,
        hallway_doors_min: None,
        hallway_doors: None,
    };

    /// A grid from rows of `#` (wall), `.` (floor) and `?` (unknown), 0.1 m per pixel.
    fn grid(rows: &[&str]) -> OccupancyGrid {
        let cells = rows
            .iter()
            .flat_map(|r| {
                r.chars().map(|c| match c {
                    '#' => OCCUPIED,
                    '.' => FREE,
                    _ => UNKNOWN,
                })
            })
            .collect();
        let frame = MapFrame { resolution: 0.1, origin: [0.0, 0.0, 0.0], width: rows[0].len(), height: rows.len() };
        OccupancyGrid::new(frame, cells)
    }

    /// A building: the rows `inside` (of equal length) walled round, with unknown space
    /// around the walls.
    fn building(inside: &[String]) -> OccupancyGrid {
        let w = inside[0].len();
        let mut rows: Vec<String> = vec!["?".repeat(w + 4), format!("?{}?", "#".repeat(w + 2))];
        rows.extend(inside.iter().map(|r| format!("?#{r}#?")));
        rows.extend([format!("?{}?", "#".repeat(w + 2)), "?".repeat(w + 4)]);
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        grid(&refs)
    }

    /// Two rooms of 3 m × 2 m side by side, a wall between them with a door `door` pixels wide,
    /// and unknown space around the building.
    fn two_rooms(door: usize) -> OccupancyGrid {
        let inside: Vec<String> = (0..20)
            .map(|r| {
                let wall = if (8..8 + door).contains(&r) { '.' } else { '#' };
                format!("{}{}{}", ".".repeat(30), wall, ".".repeat(30))
            })
            .collect();
        building(&inside)
    }

    #[test]
    fn a_door_in_a_wall_parts_two_rooms_and_joins_them() {
        let s = segment(&two_rooms(9), &[0.0, -std::f64::consts::FRAC_PI_2], &SPEC, &RoomParams::default());
        assert_eq!(s.rooms.len(), 2, "{:?}", s.rooms);
        assert_eq!(s.doors.len(), 1);
        assert_eq!(s.doors[0].rooms, [0, 1]);
        assert!((s.doors[0].width_m - 0.9).abs() < 1e-9, "{}", s.doors[0].width_m);
        // each room is its 3 m × 2 m of floor with half of the wall and door around it at most
        for r in &s.rooms {
            assert!(r.area_m2 >= 6.0 && r.area_m2 < 7.5, "{}", r.area_m2);
        }
        // the outline of a rectangle simplifies to its four corners
        assert_eq!(s.rooms[0].outline.len(), 4, "{:?}", s.rooms[0].outline);
    }

    /// Floor 5 m wide and `rows` deep, walled, with a desk drawn as a closed outline (1.2 m ×
    /// 1.2 m of floor inside) from row `desk`, and, at row `wall` if any, a wall with a 0.9 m
    /// door across the floor.
    fn floor_with_desk(rows: usize, desk: usize, wall: Option<usize>) -> OccupancyGrid {
        let inside: Vec<String> = (0..rows)
            .map(|r| {
                if r == desk || r == desk + 13 {
                    format!("{}{}{}", ".".repeat(18), "#".repeat(14), ".".repeat(18))
                } else if r > desk && r < desk + 13 {
                    format!("{}#{}#{}", ".".repeat(18), ".".repeat(12), ".".repeat(18))
                } else if Some(r) == wall {
                    format!("{}{}{}", "#".repeat(20), ".".repeat(9), "#".repeat(21))
                } else {
                    ".".repeat(50)
                }
            })
            .collect();
        building(&inside)
    }

    #[test]
    fn floor_closed_in_by_a_desk_belongs_to_the_room_around_it() {
        let s = segment(&floor_with_desk(30, 8, None), &[0.0], &SPEC, &RoomParams::default());
        let areas: Vec<f64> = s.rooms.iter().map(|r| r.area_m2).collect();
        assert_eq!(s.rooms.len(), 1, "one room, the desk's inside in it: {areas:?}");
        assert!(areas[0] >= 15.0, "the whole floor: {areas:?}");
        assert!(s.raster.iter().filter(|&&l| l != 0).all(|&l| l == 1));
    }

    #[test]
    fn a_door_keeps_its_rooms_when_floor_before_them_joins_another() {
        // room A above, with a desk whose inside comes second in raster order; room B below,
        // through a door in the wall between: after the desk joins A, the door is [0, 1]
        let s = segment(&floor_with_desk(51, 4, Some(30)), &[0.0], &SPEC, &RoomParams::default());
        let areas: Vec<f64> = s.rooms.iter().map(|r| r.area_m2).collect();
        assert_eq!(s.rooms.len(), 2, "{areas:?}");
        assert_eq!(s.doors.len(), 1);
        assert_eq!(s.doors[0].rooms, [0, 1]);
        for (k, room) in s.rooms.iter().enumerate() {
            assert_eq!(room.pixels, s.raster.iter().filter(|&&l| l == k as u32 + 1).count());
        }
        assert!(s.raster.iter().all(|&l| l <= 2));
        // A (30 rows, the desk in it) is the first room, B (20 rows) the second
        assert!(areas[0] > areas[1], "{areas:?}");
    }

    #[test]
    fn an_opening_wider_than_a_door_is_one_room_and_a_crack_is_no_door() {
        let wide = segment(&two_rooms(15), &[0.0], &SPEC, &RoomParams::default());
        assert_eq!((wide.rooms.len(), wide.doors.len()), (1, 0));
        let crack = segment(&two_rooms(3), &[0.0], &SPEC, &RoomParams::default());
        assert_eq!((crack.rooms.len(), crack.doors.len()), (2, 0));
    }

    #[test]
    fn a_corridor_between_partitions_that_line_up_is_not_cut_across() {
        // a corridor 1.0 m wide, rooms on both sides whose partitions meet it on one line:
        // beside the gap across the corridor lie the corridor's walls, seen across (no free
        // floor across them), so the partitions are no jambs of it
        let mut rows: Vec<String> = vec!["?".repeat(65)];
        rows.push(format!("?{}?", "#".repeat(63)));
        for r in 0..40 {
            let partition = if r == 20 { "#".repeat(30) } else { format!("{}#", ".".repeat(29)) };
            let right = if r == 20 { "#".repeat(21) } else { format!("#{}", ".".repeat(20)) };
            let row = format!("?#{}{}{}#?", partition, ".".repeat(10), right);
            rows.push(row);
        }
        rows.push(format!("?{}?", "#".repeat(63)));
        rows.push("?".repeat(65));
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let s = segment(&grid(&refs), &[0.0], &SPEC, &RoomParams::default());
        let areas: Vec<f64> = s.rooms.iter().map(|r| r.area_m2).collect();
        assert_eq!(s.rooms.len(), 5, "a corridor and four rooms: {areas:?}");
    }

    #[test]
    fn a_narrow_corridor_along_the_building_is_not_cut_across() {
        // a corridor 1 m wide between the outside (unknown) and a wall with rooms behind it:
        // seen across, the outside is a long run that is no wall, so nothing closes
        let mut rows: Vec<String> = vec!["?".repeat(60)];
        rows.push(format!("?{}?", "#".repeat(58)));
        for _ in 0..10 {
            rows.push(format!("?#{}#?", ".".repeat(56)));
        }
        rows.push(format!("?#{}#?", "#".repeat(56)));
        for _ in 0..20 {
            rows.push(format!("?#{}#{}#?", ".".repeat(27), ".".repeat(28)));
        }
        rows.push(format!("?{}?", "#".repeat(58)));
        rows.push("?".repeat(60));
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let s = segment(&grid(&refs), &[0.0], &SPEC, &RoomParams::default());
        assert_eq!(
            s.rooms.len(),
            3,
            "corridor and two rooms: {:?}",
            s.rooms.iter().map(|r| r.area_m2).collect::<Vec<_>>()
        );
        assert!(s.rooms.iter().any(|r| (r.area_m2 - 5.6).abs() < 0.6));
    }
}
