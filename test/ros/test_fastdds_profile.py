"""The nodes' Fast DDS profile: used unless the user has a profile, and accepted by Fast DDS."""

import os
import time

from geometry_msgs.msg import WrenchStamped

from sauvim_thrusters.ros.fastdds import FASTDDS_PROFILE, FASTDDS_PROFILE_ENV, use_fastdds_profile
from support import NodeProcess, wait_until


def test_profile_is_used_when_the_user_has_none(tmp_path):
    environ = {}
    assert use_fastdds_profile(environ, cwd=str(tmp_path))
    assert environ == {FASTDDS_PROFILE_ENV: str(FASTDDS_PROFILE)}
    assert FASTDDS_PROFILE.is_file()


def test_a_profile_of_the_user_wins(tmp_path):
    environ = {FASTDDS_PROFILE_ENV: '/etc/my_fastdds.xml'}
    assert not use_fastdds_profile(environ, cwd=str(tmp_path))
    assert environ == {FASTDDS_PROFILE_ENV: '/etc/my_fastdds.xml'}
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<profiles/>')
    environ = {}
    assert not use_fastdds_profile(environ, cwd=str(tmp_path))
    assert environ == {}


def test_an_empty_variable_means_fast_dds_defaults(tmp_path):
    environ = {FASTDDS_PROFILE_ENV: ''}
    assert not use_fastdds_profile(environ, cwd=str(tmp_path))
    assert environ == {}  # Fast DDS would log an error for the empty path


def test_fast_dds_parses_the_profile(probe):
    assert FASTDDS_PROFILE_ENV not in os.environ  # the nodes pick the profile themselves
    ns = f'/profile_{time.monotonic_ns() % 10**6}'
    process = NodeProcess('allocator_node', namespace=ns)
    pub = probe.publisher(WrenchStamped, f'{ns}/cmd_wrench')
    try:
        assert wait_until(lambda: pub.get_subscription_count() > 0, 15.0), process.output()
    finally:
        assert process.stop() == 0, process.output()
    assert 'XMLPARSER' not in process.output()  # Fast DDS's complaint about a profile


def test_the_profile_keeps_its_timing_settings():
    # the writers' NACK suppression (CPU at every rate) and the 0.5 s participant
    # announcement (start-up among the package's nodes): docs/runtime.md
    from xml.etree import ElementTree
    ns = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ElementTree.parse(FASTDDS_PROFILE).getroot()

    def nanoseconds(path):
        element = root.find(path, ns)
        return (int(element.find('f:sec', ns).text) * 1_000_000_000
                + int(element.find('f:nanosec', ns).text))  # ns

    assert nanoseconds('f:data_writer/f:times/f:nackSupressionDuration') == 30_000_000
    assert nanoseconds('f:participant/f:rtps/f:builtin/f:discovery_config/f:leaseAnnouncement') \
        == 500_000_000
    assert root.find('f:participant', ns).get('is_default_profile') == 'true'
