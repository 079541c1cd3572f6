"""The paper's analytic divergence method, corrected (numpy only).

Closest approach and the situational-disturbance matrix (:mod:`.cpa`), the
collision cone every area is made of (:mod:`.cone`), the dangerous areas
(:mod:`.areas`), conflict bands (:mod:`.bands`), nearest safe manoeuvres
(:mod:`.nearest`), the check of a joint manoeuvre against the other UAVs and the
paper's procedure for an encounter (:mod:`.third`: :func:`resolve_analytic`).
"""

from .areas import (BoundaryCurve, SpeedArea, course_area_boundary, course_speed_boundary,
                    dangerous_course_speed, dangerous_courses, dangerous_speeds, speed_area)
from .bands import course_bands, speed_bands
from .cone import CollisionCone
from .cpa import (ClosestApproach, DisturbanceMatrix, closest_approach, closest_approach_arrays,
                  closest_approach_many, disturbance_matrix, pairwise_closest_approach)
from .nearest import (NearestSafe, SafeCourses, SafeCoursesBatch, SafeCourseSpeed, SafeSpeeds,
                      nearest_safe_course_speed, nearest_safe_courses, nearest_safe_courses_batch,
                      nearest_safe_speeds)
from .third import (AnalyticResolution, JointCheck, ManoeuvreKind, Motion, PairApproach, check_joint_manoeuvre,
                    most_dangerous_pair, resolve_analytic)

__all__ = [
    "AnalyticResolution", "BoundaryCurve", "ClosestApproach", "CollisionCone", "DisturbanceMatrix",
    "JointCheck", "ManoeuvreKind", "Motion", "NearestSafe", "PairApproach", "SafeCourseSpeed",
    "SafeCourses", "SafeCoursesBatch", "SafeSpeeds", "SpeedArea", "check_joint_manoeuvre",
    "closest_approach", "closest_approach_arrays", "closest_approach_many", "course_area_boundary",
    "course_bands", "course_speed_boundary", "dangerous_course_speed", "dangerous_courses",
    "dangerous_speeds", "disturbance_matrix", "most_dangerous_pair", "nearest_safe_course_speed",
    "nearest_safe_courses", "nearest_safe_courses_batch", "nearest_safe_speeds",
    "pairwise_closest_approach", "resolve_analytic", "speed_area", "speed_bands",
]
