//! The layout a session recording asks the viewer for: the 3-D world (robot, objects, ECVDs,
//! hand paths, candidates) large on the left; on the right the merit image over two grasp
//! dimensions and the learner's scalars on the `trial` timeline.

use rerun::blueprint::{
    Blueprint, Horizontal, Spatial2DView, Spatial3DView, TextDocumentView, TimePanel,
    TimeSeriesView, Vertical,
};

/// The session blueprint. Entity paths as `session_recording.rs` logs them.
pub fn session_blueprint() -> Blueprint {
    let world = Spatial3DView::new("scene: robot, objects, ECVDs, hand paths").with_origin("world");
    let merit = Spatial2DView::new("merit over grasp x → and y ↑").with_origin("learner");
    let reward = TimeSeriesView::new("reward, μ, σ per trial")
        .with_origin("trial")
        .with_contents(["$origin/reward", "$origin/mean", "$origin/std"]);
    let exploitation = TimeSeriesView::new("exploitation μ/M per trial")
        .with_origin("trial")
        .with_contents(["$origin/exploitation"]);
    let about = TextDocumentView::new("session").with_origin("session");
    let side = Vertical::new([
        merit.into(),
        reward.into(),
        exploitation.into(),
        about.into(),
    ])
    .with_row_shares([3.0, 2.0, 2.0, 0.6]);
    Blueprint::new(Horizontal::new([world.into(), side.into()]).with_column_shares([2.0, 1.0]))
        .with_time_panel(TimePanel::new().with_timeline("trial"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blueprint_is_one_store_of_views_activated_when_complete() {
        use rerun::log::LogMsg;
        let (rec, storage) = rerun::RecordingStreamBuilder::new("grasplab")
            .memory()
            .unwrap();
        session_blueprint()
            .send(&rec, rerun::blueprint::BlueprintActivation::default())
            .unwrap();
        rec.flush_blocking().unwrap();
        let msgs = storage.take();
        let blueprint_ids: std::collections::BTreeSet<String> = msgs
            .iter()
            .filter(|m| m.store_id().kind() == rerun::StoreKind::Blueprint)
            .map(|m| format!("{:?}", m.store_id()))
            .collect();
        assert_eq!(blueprint_ids.len(), 1, "{blueprint_ids:?}");
        // The viewport, two containers and five views, at least.
        let parts = msgs
            .iter()
            .filter(|m| {
                matches!(m, LogMsg::ArrowMsg(id, _) if id.kind() == rerun::StoreKind::Blueprint)
            })
            .count();
        assert!(parts >= 8, "{parts} blueprint chunks");
        let last = msgs
            .iter()
            .rposition(|m| m.store_id().kind() == rerun::StoreKind::Blueprint)
            .unwrap();
        match &msgs[last] {
            LogMsg::BlueprintActivationCommand(cmd) => {
                assert!(cmd.make_active, "the layout is shown at once");
                assert_eq!(
                    format!("{:?}", cmd.blueprint_id),
                    *blueprint_ids.first().unwrap()
                );
            }
            other => panic!("the blueprint ends with {other:?}, not its activation"),
        }
    }
}
