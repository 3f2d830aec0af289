//! A hand as one skinned mesh: a small cube around every joint, bound wholly to that joint,
//! and a box swept along every bone between its two joints' cubes. Each vertex follows its
//! joint exactly (inverse bind matrices are the identity, the vertices are offsets from the
//! joint), so animating the joints' translations moves the whole hand, bones stretching
//! between them, in any viewer that skins — without a rotation per bone per frame.

/// Half the side of a joint's cube, metres: 4 mm, about a finger joint's radius in view.
pub const JOINT_HALF_SIDE_M: f32 = 0.004;

/// The 8 corners of a cube, as signs of its half side.
const CORNERS: [[f32; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// The cube's 12 triangles, outward.
const FACES: [[u16; 3]; 12] = [
    [0, 2, 1],
    [0, 3, 2],
    [4, 5, 6],
    [4, 6, 7],
    [0, 1, 5],
    [0, 5, 4],
    [2, 3, 7],
    [2, 7, 6],
    [1, 2, 6],
    [1, 6, 5],
    [3, 0, 4],
    [3, 4, 7],
];

/// The cube's 12 edges.
const EDGES: [[u16; 2]; 12] = [
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 0],
    [4, 5],
    [5, 6],
    [6, 7],
    [7, 4],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

/// The skinned mesh's vertex data and triangles.
#[derive(Debug, Default, PartialEq)]
pub struct HandMesh {
    /// Offsets from each vertex's joint, glTF frame.
    pub positions: Vec<[f32; 3]>,
    /// `JOINTS_0`: the vertex's joint (its index in the skin), then three unused slots.
    pub joints: Vec<[u8; 4]>,
    /// `WEIGHTS_0`: all on the first joint.
    pub weights: Vec<[f32; 4]>,
    /// Triangles.
    pub indices: Vec<u16>,
}

/// The mesh of `joints` skin slots, with a box along each bone of `bones` (pairs of slots).
pub fn hand(joints: usize, bones: &[(usize, usize)]) -> HandMesh {
    let mut mesh = HandMesh::default();
    for slot in 0..joints {
        for c in CORNERS {
            mesh.positions.push(c.map(|s| s * JOINT_HALF_SIDE_M));
            mesh.joints.push([slot as u8, 0, 0, 0]);
            mesh.weights.push([1.0, 0.0, 0.0, 0.0]);
        }
        let base = (slot * 8) as u16;
        mesh.indices
            .extend(FACES.iter().flatten().map(|&i| base + i));
    }
    for &(a, b) in bones {
        let (a, b) = ((a * 8) as u16, (b * 8) as u16);
        for [i, j] in EDGES {
            mesh.indices
                .extend([a + i, a + j, b + j, a + i, b + j, b + i]);
        }
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_vertex_belongs_to_one_joint_and_bones_join_two() {
        let mesh = hand(3, &[(0, 1), (1, 2)]);
        assert_eq!(mesh.positions.len(), 24);
        assert_eq!(mesh.indices.len(), 3 * 12 * 3 + 2 * 12 * 6);
        assert!(mesh.weights.iter().all(|w| w.iter().sum::<f32>() == 1.0));
        // The first bone's triangles use vertices of joints 0 and 1 only, and both of them.
        let bone = &mesh.indices[3 * 36..3 * 36 + 72];
        let owners: std::collections::BTreeSet<u8> =
            bone.iter().map(|&v| mesh.joints[v as usize][0]).collect();
        assert_eq!(owners, [0, 1].into());
        assert!(
            mesh.indices
                .iter()
                .all(|&v| (v as usize) < mesh.positions.len())
        );
    }
}
