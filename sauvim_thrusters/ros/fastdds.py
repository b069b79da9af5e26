"""The nodes' Fast DDS profile and when it applies.

``fastdds_profile.xml`` (its comments say what it changes and why). Fast DDS reads a profile
from FASTRTPS_DEFAULT_PROFILES_FILE, else ./DEFAULT_FASTRTPS_PROFILES.xml; a user's either
wins, and the variable set empty means Fast DDS's own defaults (Fast DDS itself would log an
error for the empty path, so it is removed).
"""

from __future__ import annotations

import os
from pathlib import Path

FASTDDS_PROFILE = Path(__file__).with_name('fastdds_profile.xml')
FASTDDS_PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
_FASTDDS_DEFAULT_FILE = 'DEFAULT_FASTRTPS_PROFILES.xml'


def use_fastdds_profile(environ=os.environ, cwd: str = '.') -> bool:
    """Point Fast DDS at FASTDDS_PROFILE unless the user has a profile; whether it did.
    Before rclpy.init: Fast DDS reads the profile when the first participant is created."""
    if environ.get(FASTDDS_PROFILE_ENV) == '':
        del environ[FASTDDS_PROFILE_ENV]
        return False
    if FASTDDS_PROFILE_ENV in environ or Path(cwd, _FASTDDS_DEFAULT_FILE).exists():
        return False
    environ[FASTDDS_PROFILE_ENV] = str(FASTDDS_PROFILE)
    return True
