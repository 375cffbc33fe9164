// The soft spot shadows' reach and the spot atlas's depth ranges (spot_range.frag builds them,
// direct.frag reads them). SPOT_RANGE_CELL (texels a side of a cell) comes from
// app/passes/shadow.py as a define.
const float SPOT_MAX_TEXELS = 32.0;  // the widest blocker search and kernel radius, in texels
// cells either side of a cell that hold every texel a search from inside it reads (its radius
// plus the texel a tap's position rounds into)
const int SPOT_RANGE_REACH = (int(SPOT_MAX_TEXELS) + SPOT_RANGE_CELL) / SPOT_RANGE_CELL;
