"""Print docs/testing.md's table of the round-three hostile suite: cases per category, counted from the tests.

    .venv/bin/python -m tools.docs.hostile

Collects tests/test_hostile_round3.py and tests/test_api_types.py (``pytest --collect-only``) and counts the
collected cases of each test function; the category of each function is in CATEGORIES below (a function not
listed is an error, so a new test cannot be left out of the table).
"""

from __future__ import annotations

import collections
import subprocess
import sys

FILES = ["tests/test_hostile_round3.py", "tests/test_api_types.py"]
CATEGORIES = {
    "concurrent runs on one folder": ["test_a_second_run_into_a_held_folder_is_refused_at_once",
                                      "test_animate_into_a_held_folder_is_refused",
                                      "test_two_runs_started_together_one_wins_one_is_told",
                                      "test_the_workers_of_one_study_share_its_folder"],
    "paths and files that are not what they seem": ["test_an_output_folder_that_is_a_symlink_loop",
                                                    "test_files_that_are_not_regular_files",
                                                    "test_a_truncated_trajectory_npz_as_controls",
                                                    "test_a_controls_file_for_another_robot"],
    "sizes and magnitudes": ["test_solver_options_outside_ipopts_range", "test_an_option_ipopt_refuses_is_bad_input",
                             "test_a_urdf_chain_beyond_the_size_limit", "test_animations_are_bounded_and_say_so"],
    "messages a person can act on": ["test_a_look_alike_hyphen_is_named", "test_byte_order_marks_are_accepted",
                                     "test_control_characters_from_a_file_are_escaped",
                                     "test_the_hint_of_an_infeasible_problem_fits_it",
                                     "test_timing_errors_beyond_the_motion_are_refused"],
    "the Python API's types": ["test_a_wrong_type_is_refused_where_it_is_passed",
                               "test_the_message_says_what_is_expected"],
}


def main() -> int:
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", *FILES],
                         capture_output=True, text=True, check=True).stdout
    per_function = collections.Counter(line.split("::")[1].split("[")[0] for line in out.splitlines() if "::" in line)
    listed = {f for fs in CATEGORIES.values() for f in fs}
    missing = set(per_function) - listed
    if missing:
        print(f"functions without a category: {sorted(missing)}", file=sys.stderr)
        return 1
    print("| category | cases |\n|---|---|")
    for category, functions in CATEGORIES.items():
        print(f"| {category} | {sum(per_function[f] for f in functions)} |")
    print(f"| all | {sum(per_function.values())} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
