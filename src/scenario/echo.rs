//! How a [`Scenario`] serialises: the scenario file's own keys (`uav`, `target`, `threat`,
//! `popup`), defaults filled, headings in radians — the `scenario` section of `plan.json` and
//! `sim.json`. With an origin, `origin` is echoed and every UAV, target, threat and pop-up
//! carries `lat_lon = [lat, lon]` beside its `position`; the section still loads back to an equal
//! scenario (the loader accepts both when they agree, see `load::geo`).

use super::Scenario;
use crate::geo::{Located, Projection};
use serde::ser::{SerializeStruct, Serializer};
use serde::Serialize;

impl Serialize for Scenario {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // Destructured in full so that a new field cannot be forgotten here.
        let Scenario {
            name,
            origin,
            region,
            weights,
            planner,
            simulation,
            attrition,
            uavs,
            targets,
            threats,
            popups,
            altitudes_assigned: _,
            notes: _,
        } = self;
        let proj = origin.map(Projection::new);
        let proj = proj.as_ref();
        let mut st = s.serialize_struct("Scenario", 9 + usize::from(origin.is_some()) + usize::from(attrition.is_some()))?;
        st.serialize_field("name", name)?;
        if let Some(o) = origin {
            st.serialize_field("origin", o)?;
        }
        st.serialize_field("region", region)?;
        st.serialize_field("weights", weights)?;
        st.serialize_field("planner", planner)?;
        st.serialize_field("simulation", simulation)?;
        if let Some(a) = attrition {
            st.serialize_field("attrition", a)?;
        }
        st.serialize_field("uav", &Located::new(uavs, proj, |u| u.position))?;
        st.serialize_field("target", &Located::new(targets, proj, |t| t.position))?;
        st.serialize_field("threat", &Located::new(threats, proj, |t| t.position))?;
        st.serialize_field("popup", &Located::new(popups, proj, |t| t.position))?;
        st.end()
    }
}
