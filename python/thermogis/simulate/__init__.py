"""The simulated survey: a virtual district, a virtual drone and everything it knows (ground truth).

Public entry points::

    d = district("campus", seed=0)              # mesh + material/component per face
    field = TemperatureField(d)                 # winter-morning surface temperatures
    plan = flight(d.extent, pattern="grid", altitude=60, camera_angle=30)
    simulate_survey("survey/", SurveyConfig())  # writes a complete survey folder
    thermogis.simulate.demo.run_demo("demo_out") # simulate, fuse, report (`thermogis demo`)
"""

from __future__ import annotations

from .district import District, district
from .flight import Flight, flight
from .sensor import SensorModel
from .survey import Survey, SurveyConfig, load_truth, simulate_survey
from .temperature import TemperatureField

__all__ = ["District", "Flight", "SensorModel", "Survey", "SurveyConfig", "TemperatureField",
           "district", "flight", "load_truth", "simulate_survey"]
