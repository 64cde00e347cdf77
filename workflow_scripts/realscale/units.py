"""Unit conversions, each written once: volumes in mL, lengths in metres."""

#: Cubic metres to millilitres.
ML_PER_CUBIC_METRE = 1e6
#: Metres to centimetres.
CM_PER_METRE = 100.0
#: A dataset's mesh units to metres.
METRES_PER_UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
