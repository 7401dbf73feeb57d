"""The simulated survey: a virtual district, a virtual drone and everything it knows (ground truth).

Public entry points::

    d = district("campus", seed=0)              # mesh + material/component per face
    field = TemperatureField(d)                 # winter-morning surface temperatures
    plan = flight(d.extent, pattern="grid", altitude=60, camera_angle=30)
    simulate_survey("survey/", SurveyConfig())  # writes a complete survey folder
"""

from __future__ import annotations

from .district import District, district
from .flight import Flight, flight
from .temperature import TemperatureField

__all__ = ["District", "Flight", "TemperatureField", "district", "flight"]
