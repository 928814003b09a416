//! Skins and the rule that a skinned instance's joints are in its scene.

#[allow(clippy::wildcard_imports)]
use super::*;

impl Importer<'_> {
    pub(super) fn skin(
        &mut self,
        skin: &gltf::Skin,
        rig_of: &[usize],
    ) -> Result<Skin, ImportError> {
        let index = skin.index();
        let joints: Vec<usize> = skin.joints().map(|j| rig_of[j.index()]).collect();
        if joints.is_empty() {
            return Err(ImportError::Skin {
                skin: index,
                reason: "no joints".into(),
            });
        }
        if joints.len() > usize::from(u16::MAX) + 1 {
            return Err(ImportError::Skin {
                skin: index,
                reason: format!(
                    "{} joints exceed the 65536 JOINTS_n can address",
                    joints.len()
                ),
            });
        }
        let inverse_bind = match skin.inverse_bind_matrices() {
            Some(a) => {
                let (v, _) = self.read_f32(
                    &a,
                    "inverseBindMatrices",
                    &[Dimensions::Mat4],
                    Allowed::Float,
                )?;
                let m: Vec<Mat4> = v.chunks_exact(16).map(Mat4::from_cols_slice).collect();
                if m.len() < joints.len() {
                    return Err(ImportError::Skin {
                        skin: index,
                        reason: format!(
                            "{} inverse bind matrices for {} joints",
                            m.len(),
                            joints.len()
                        ),
                    });
                }
                m[..joints.len()].to_vec()
            }
            None => vec![Mat4::IDENTITY; joints.len()],
        };
        Ok(Skin {
            name: skin.name().map(str::to_string),
            joints,
            inverse_bind,
            skeleton: skin.skeleton().map(|s| rig_of[s.index()]),
        })
    }
}

/// A skinned mesh instance in a scene needs all its skin's joints in that scene.
pub(super) fn check_skin_scenes(rig: &Rig) -> Result<(), ImportError> {
    for (s, member) in rig
        .scenes
        .iter()
        .map(|scene| rig.scene_membership(scene))
        .enumerate()
    {
        for (i, node) in rig.nodes.iter().enumerate() {
            let Some(skin) = node.skin else { continue };
            if !member[i] {
                continue;
            }
            if let Some(&j) = rig.skins[skin].joints.iter().find(|&&j| !member[j]) {
                return Err(ImportError::Skin {
                    skin,
                    reason: format!(
                        "joint node {} is not in scene {s}, which instances the skin at node {}",
                        rig.nodes[j].gltf_index, node.gltf_index
                    ),
                });
            }
        }
    }
    Ok(())
}
