//! Rooms with their labels (issue #20): the rooms the free space falls into
//! ([`crate::places::segment_rooms`]), each labelled by the rule file through the faces on its
//! floor, their doors and the room graph through them, as facts and as a raster.
//!
//! A rule file marks the labels whose faces make rooms (`room`) or hallways (`hallway`) and
//! states how the site's doors and walls measure; a room takes the room-making label that
//! covers most of its pixels; a piece of free space no room-making label covers is a room
//! without a label. Where the rule file says so, the room graph overrules the faces: a
//! hallway with fewer doors than `hallway_doors_min` is a room, a room with at least
//! `hallway_doors` doors a hallway, each taking the label of its new kind that covers most
//! of its floor (or the table's first of that kind).

use crate::decomposition::Decomposition;
use crate::facts::{double, Emitter};
use crate::grid::OccupancyGrid;
use crate::places::{segment_rooms, Door, RoomParams, RoomShape, Segmentation};
use crate::rules::{ast::RoomKind, Program};
use crate::vocab::sm;
use oxigraph::model::{NamedNode, Quad};

/// One labelled room.
#[derive(Debug, Clone, PartialEq)]
pub struct Room {
    pub shape: RoomShape,
    /// Index into the program's labels: the room-making label covering most of its floor;
    /// `None` where no room-making label covers any (faces too small or cluttered for the
    /// rules to label), a room all the same.
    pub label: Option<usize>,
    pub kind: RoomKind,
    /// The faces of a room-making label whose pixels in rooms lie most in this one.
    pub faces: Vec<usize>,
}

/// The labelled rooms of a map.
#[derive(Debug, Clone, PartialEq)]
pub struct Rooms {
    pub width: usize,
    pub height: usize,
    /// Per pixel, row-major from the top: 0 no room, k + 1 room k.
    pub raster: Vec<u32>,
    pub rooms: Vec<Room>,
    pub doors: Vec<Door>,
}

/// The named graph the rooms' facts go to.
pub fn graph(program: &Program) -> String {
    format!("{}rooms", program.namespace)
}

/// The rooms of `grid` (the map as scanned) segmented along the orientations `angles`, if
/// `program` makes any.
pub fn segment(grid: &OccupancyGrid, angles: &[f64], program: &Program, params: &RoomParams) -> Option<Segmentation> {
    program.rooms.map(|spec| segment_rooms(grid, angles, &spec, params))
}

/// The rooms `found` by [`segment`], labelled through the faces of `dec` and their labels,
/// their [`facts`] added to `store`.
pub fn insert_rooms(
    store: &oxigraph::store::Store,
    found: Segmentation,
    dec: &Decomposition,
    face_label: &[Option<usize>],
    program: &Program,
    base: &str,
) -> Result<Rooms, oxigraph::store::StorageError> {
    let rooms = label(found, dec, face_label, program);
    for q in facts(&rooms, program, dec, base) {
        store.insert(&q)?;
    }
    Ok(rooms)
}

fn label(seg: Segmentation, dec: &Decomposition, face_label: &[Option<usize>], program: &Program) -> Rooms {
    let faces = dec.face_raster();
    let n = seg.rooms.len();
    let labels = program.labels.len();
    // pixels per room and room-making label; pixels per face and room
    let mut votes = vec![0usize; n * labels];
    let mut face_rooms: Vec<Vec<(usize, usize)>> = vec![Vec::new(); face_label.len()];
    for (i, &r) in seg.raster.iter().enumerate() {
        let f = faces[i];
        if r == 0 || f == u32::MAX {
            continue;
        }
        let (r, f) = (r as usize - 1, f as usize);
        let Some(l) = face_label[f].filter(|&l| program.labels[l].room.is_some()) else { continue };
        votes[r * labels + l] += 1;
        match face_rooms[f].iter_mut().find(|x| x.0 == r) {
            Some(x) => x.1 += 1,
            None => face_rooms[f].push((r, 1)),
        }
    }
    let mut doors = vec![0usize; n];
    for d in &seg.doors {
        doors[d.rooms[0]] += 1;
        doors[d.rooms[1]] += 1;
    }
    let spec = program.rooms.as_ref();
    // the label of `kind` (any kind: `None`) covering most of a room's floor
    let best = |v: &[usize], kind: Option<RoomKind>| {
        (0..labels)
            .filter(|&l| v[l] > 0 && kind.is_none_or(|k| program.labels[l].room == Some(k)))
            .max_by(|&a, &b| v[a].cmp(&v[b]).then(b.cmp(&a)))
    };
    let mut rooms: Vec<Room> = seg
        .rooms
        .into_iter()
        .enumerate()
        .map(|(k, shape)| {
            let v = &votes[k * labels..(k + 1) * labels];
            let mut label = best(v, None);
            let mut kind = label.and_then(|l| program.labels[l].room).unwrap_or(RoomKind::Room);
            // the room's place in the room graph overrules its faces: hallways lead to many
            // rooms, a room off a hallway has one or two doors
            let wanted = match (kind, spec.and_then(|s| s.hallway_doors_min), spec.and_then(|s| s.hallway_doors)) {
                (RoomKind::Hallway, Some(min), _) if doors[k] < min => Some(RoomKind::Room),
                (RoomKind::Room, _, Some(many)) if doors[k] >= many => Some(RoomKind::Hallway),
                _ => None,
            };
            if let Some(w) = wanted {
                kind = w;
                label = best(v, Some(w)).or_else(|| program.labels.iter().position(|l| l.room == Some(w)));
            }
            Room { shape, label, kind, faces: Vec::new() }
        })
        .collect();
    for (f, list) in face_rooms.iter().enumerate() {
        if let Some(&(r, _)) = list.iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))) {
            rooms[r].faces.push(f);
        }
    }
    Rooms { width: seg.width, height: seg.height, raster: seg.raster, rooms, doors: seg.doors }
}

/// The rooms' facts in the graph [`graph`]: `room/K a sm:Room` (and `sm:Hallway`), its label,
/// area, faces (`face/F sm:inRoom room/K` too) and outline; `door/D a sm:Door` joining two
/// rooms, its width and line; `room/A sm:adjacentRoom room/B` both ways through each door.
pub fn facts(rooms: &Rooms, program: &Program, dec: &Decomposition, base: &str) -> Vec<Quad> {
    let mut e = Emitter::new(base);
    let map = NamedNode::new_unchecked(base);
    let to_world = |p: [f64; 2]| dec.frame.to_world(p);
    for (k, r) in rooms.rooms.iter().enumerate() {
        let n = e.iri(&format!("room/{k}"));
        e.add(&n, oxigraph::model::vocab::rdf::TYPE.into_owned(), sm("Room"));
        if r.kind == RoomKind::Hallway {
            e.add(&n, oxigraph::model::vocab::rdf::TYPE.into_owned(), sm("Hallway"));
        }
        e.add(&n, sm("inMap"), map.clone());
        if let Some(l) = r.label {
            e.add(&n, sm("roomLabel"), NamedNode::new_unchecked(program.labels[l].iri.as_str()));
        }
        e.add(&n, sm("roomArea"), double(r.shape.area_m2));
        for &f in &r.faces {
            let face = e.iri(&format!("face/{f}"));
            e.add(&n, sm("hasFace"), face.clone());
            e.add(&face, sm("inRoom"), n.clone());
        }
        let mut ring: Vec<[f64; 2]> = r.shape.outline.iter().map(|&p| to_world(p)).collect();
        // the outline's bounding box, for stores without GeoSPARQL functions
        for (axis, i) in [("X", 0), ("Y", 1)] {
            let (lo, hi) =
                ring.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[i]), hi.max(p[i])));
            e.add(&n, sm(&format!("min{axis}")), double(lo));
            e.add(&n, sm(&format!("max{axis}")), double(hi));
        }
        ring.push(ring[0]);
        e.geometry(&n, format!("POLYGON(({}))", crate::facts::coords(&ring)));
    }
    for (d, door) in rooms.doors.iter().enumerate() {
        let n = e.iri(&format!("door/{d}"));
        e.add(&n, oxigraph::model::vocab::rdf::TYPE.into_owned(), sm("Door"));
        e.add(&n, sm("inMap"), map.clone());
        let [a, b] = door.rooms.map(|k| e.iri(&format!("room/{k}")));
        e.add(&n, sm("connectsRoom"), a.clone());
        e.add(&n, sm("connectsRoom"), b.clone());
        e.add(&n, sm("doorWidth"), double(door.width_m));
        e.add(&a, sm("adjacentRoom"), b.clone());
        e.add(&b, sm("adjacentRoom"), a);
        e.geometry(&n, format!("LINESTRING({})", crate::facts::coords(&door.ends.map(to_world))));
    }
    e.into_graph(&NamedNode::new_unchecked(graph(program)))
}

/// `rooms.png`'s pixels: the room number (k + 1) of each pixel as 16 bits, 0 where no room
/// is; rooms past 65 535 share the last value.
pub fn raster_u16(rooms: &Rooms) -> Vec<u16> {
    rooms.raster.iter().map(|&r| r.min(u32::from(u16::MAX)) as u16).collect()
}

/// `rooms.json`: each room's number in `rooms.png`, IRI, label, kind, area, centroid (map
/// metres) and faces; each door's rooms, width and ends.
pub fn json(rooms: &Rooms, program: &Program, dec: &Decomposition, base: &str) -> serde_json::Value {
    let to_world = |p: [f64; 2]| {
        let w = dec.frame.to_world(p);
        [crate::document::round6(w[0]), crate::document::round6(w[1])]
    };
    let list: Vec<serde_json::Value> = rooms
        .rooms
        .iter()
        .enumerate()
        .map(|(k, r)| {
            serde_json::json!({
                "pixel": k + 1,
                "iri": format!("{base}room/{k}"),
                "label": r.label.map(|l| program.labels[l].name.as_str()),
                "hallway": r.kind == RoomKind::Hallway,
                "area_m2": crate::document::round6(r.shape.area_m2),
                "centroid": to_world(r.shape.centroid),
                "faces": r.faces,
                "doors": rooms.doors.iter().enumerate().filter(|(_, d)| d.rooms.contains(&k)).map(|(i, _)| i).collect::<Vec<_>>(),
            })
        })
        .collect();
    let doors: Vec<serde_json::Value> = rooms
        .doors
        .iter()
        .enumerate()
        .map(|(d, door)| {
            serde_json::json!({
                "iri": format!("{base}door/{d}"),
                "rooms": door.rooms,
                "width_m": crate::document::round6(door.width_m),
                "ends": door.ends.map(to_world),
            })
        })
        .collect();
    serde_json::json!({ "rooms": list, "doors": doors })
}
