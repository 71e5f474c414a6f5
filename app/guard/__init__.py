"""The websocket guard: what a browser may do to the demo (see docs/app.md, "Security model")."""

from app.guard.admission import AdmissionLimits
from app.guard.errors import GuardConfigError, GuardError, GuardHookError
from app.guard.guard import Guard, GuardLimits, install_guard
from app.guard.inbound import InboundLimits
from app.guard.origin import Origin, OriginPolicy
from app.guard.token_bucket import KeyedBuckets, RateLimit, TokenBucket

__all__ = [
    "AdmissionLimits",
    "Guard",
    "GuardConfigError",
    "GuardError",
    "GuardHookError",
    "GuardLimits",
    "InboundLimits",
    "KeyedBuckets",
    "Origin",
    "OriginPolicy",
    "RateLimit",
    "TokenBucket",
    "install_guard",
]
