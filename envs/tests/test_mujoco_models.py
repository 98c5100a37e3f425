"""envs/mujoco_models.py on a small scene: which numbers make a structure and which a template,
and a kept model edited to another trial equal to that trial's fresh compile, array for array
(tests/e2e/scene_compose.rs and scene_cache.rs check the same on every task's scenes)."""

import os
import tempfile
import unittest

import mujoco
import numpy as np

from envs import mujoco_models
from envs.mujoco_scene import objects_alone
from envs.tests.scenes import fragment

# Another trial of the same scene: the cabinet placed and coloured otherwise.
OTHER_TRIAL = {"x": 0.55, "rgba": "0.1 0.9 0.2 1"}


def objects(xml: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(objects_alone(xml))


class Folder:
    """Templates in a folder, with the three calls of the harness's cache (which also checks each
    file's length and digest before it hands a path over)."""

    def __init__(self, path: str):
        self.path, self.rejected = path, []

    def find(self, key: str) -> str | None:
        path = os.path.join(self.path, key + ".mjb")
        return path if os.path.isfile(path) else None

    def store(self, key: str, mjb: np.ndarray) -> None:
        with open(os.path.join(self.path, key + ".mjb"), "wb") as f:
            f.write(mjb.tobytes())

    def reject(self, key: str, reason: str) -> None:
        self.rejected.append((key, reason))


class Keys(unittest.TestCase):
    def test_two_trials_of_a_scene_share_its_structure_and_template_and_a_distractor_does_not(self):
        a, b, ball = objects(fragment()), objects(fragment(**OTHER_TRIAL)), objects(fragment(distractor=True))
        key = mujoco_models.structure_key(a)
        self.assertEqual(key, mujoco_models.structure_key(b))
        self.assertNotEqual(key, mujoco_models.structure_key(ball))
        self.assertEqual(mujoco_models.template_key(a, key), mujoco_models.template_key(b, key))

    def test_a_number_the_edit_does_not_copy_keys_another_template_of_the_same_structure(self):
        a, repainted = objects(fragment()), objects(fragment(paint="0.9 0.1 0.1 1"))
        key = mujoco_models.structure_key(a)
        self.assertEqual(key, mujoco_models.structure_key(repainted))
        self.assertNotEqual(mujoco_models.template_key(a, key), mujoco_models.template_key(repainted, key))

    def test_a_whole_scene_s_key_is_its_fragment_s(self):
        self.assertEqual(mujoco_models.whole_key(fragment()), mujoco_models.whole_key(fragment()))
        self.assertNotEqual(mujoco_models.whole_key(fragment()), mujoco_models.whole_key(fragment(x=0.5000001)))


class KeptModels(unittest.TestCase):
    def test_a_kept_model_edited_to_another_trial_equals_its_fresh_compile(self):
        kept = mujoco_models.KeptModels(kept=2)
        model, handle = kept.take(fragment(), True)
        self.assertIsNotNone(handle)
        kept.give_back(model, handle)
        edited, again = kept.take(fragment(**OTHER_TRIAL), True)
        self.assertIs(edited, model, "the kept model itself, edited")
        self.assertEqual(again[0], handle[0])
        self.assertEqual(mujoco_models.differences(edited, mujoco_models.fresh(fragment(**OTHER_TRIAL))), [])
        self.assertEqual((kept.compiled, kept.edited, kept.loaded), (1, 1, 0))

    def test_a_model_is_kept_until_more_structures_than_kept_were_given_back(self):
        kept = mujoco_models.KeptModels(kept=1)
        for xml in (fragment(), fragment(distractor=True)):
            kept.give_back(*kept.take(xml, True))
        kept.take(fragment(**OTHER_TRIAL), True)
        self.assertEqual((kept.compiled, kept.edited), (3, 0), "the first structure's model was let go")

    def test_none_kept_compiles_every_trial_and_keeps_nothing(self):
        kept = mujoco_models.KeptModels(kept=0)
        _, handle = kept.take(fragment(), True)
        self.assertIsNone(handle)
        self.assertEqual(kept.compiled, 1)

    def test_a_scene_with_an_equality_constraint_is_compiled_and_not_kept(self):
        kept = mujoco_models.KeptModels()
        model, handle = kept.take(fragment(attach=True), True)
        self.assertIsNone(handle)
        with self.assertRaises(mujoco_models.NotEditable):
            mujoco_models.Edit(model, objects(fragment(attach=True)))
        self.assertEqual(mujoco_models.differences(model, mujoco_models.fresh(fragment(attach=True))), [])


class Templates(unittest.TestCase):
    def test_a_stored_template_edited_to_another_trial_equals_its_fresh_compile(self):
        with tempfile.TemporaryDirectory() as tmp:
            folder = Folder(tmp)
            first = mujoco_models.KeptModels()
            first.take(fragment(), True, folder)
            self.assertEqual((first.compiled, len(os.listdir(tmp))), (1, 1))
            # Another worker: nothing kept, the template on disk.
            second = mujoco_models.KeptModels()
            model, handle = second.take(fragment(**OTHER_TRIAL), True, folder)
            self.assertIsNotNone(handle)
            self.assertEqual((second.compiled, second.loaded), (0, 1))
            self.assertEqual(mujoco_models.differences(model, mujoco_models.fresh(fragment(**OTHER_TRIAL))), [])
            self.assertEqual(folder.rejected, [])

    def test_a_template_of_other_objects_or_one_that_does_not_load_is_refused(self):
        with tempfile.TemporaryDirectory() as tmp:
            folder, scene = Folder(tmp), objects(fragment())
            key = mujoco_models.template_key(scene, mujoco_models.structure_key(scene))
            mujoco_models.store_template(folder, key, mujoco_models.fresh(fragment(distractor=True)))
            self.assertIsNone(mujoco_models.editable_template(folder, key, scene))
            with open(os.path.join(tmp, key + ".mjb"), "r+b") as f:
                f.truncate(1000)
            # MuJoCo warns as it refuses the file: caught, so that the test's output stays clean.
            warned, before = [], mujoco.get_mju_user_warning()
            mujoco.set_mju_user_warning(warned.append)
            try:
                self.assertIsNone(mujoco_models.load_template(folder, key))
            finally:
                mujoco.set_mju_user_warning(before)
            self.assertTrue(any("Truncated model file" in w for w in warned), warned)
            self.assertEqual([k for k, _ in folder.rejected], [key, key])
            self.assertIn("its objects are not the scene's", folder.rejected[0][1])

    def test_the_pre_pass_compiles_each_missing_template_once_and_a_worker_then_compiles_none(self):
        with tempfile.TemporaryDirectory() as tmp:
            folder = Folder(tmp)
            scenes = [(fragment(), True), (fragment(**OTHER_TRIAL), True), (fragment(distractor=True), True)]
            scenes += [(fragment(attach=True), True), (fragment(), False)]
            keys, compiled = mujoco_models.prepare(scenes, folder)
            self.assertEqual(compiled, 4, "two trials of one structure share a template; the weld's scene is compiled")
            self.assertEqual(keys[0], keys[1])
            self.assertEqual(len({keys[0], keys[2], keys[4]}), 3)
            self.assertIsNone(keys[3], "a scene the edit cannot make has no template")
            self.assertEqual(keys[4], mujoco_models.whole_key(fragment()))
            self.assertEqual(sorted(os.listdir(tmp)), sorted(k + ".mjb" for k in (keys[0], keys[2], keys[4])))
            again, compiled = mujoco_models.prepare(scenes, folder)
            # The weld's scene again (the driver's index records that it has none, and asks no more).
            self.assertEqual((again, compiled), (keys, 1), "a second pass finds every template")
            worker = mujoco_models.KeptModels()
            for xml, editable in scenes[:3] + scenes[4:]:
                model, handle = worker.take(xml, editable, folder)
                self.assertEqual(mujoco_models.differences(model, mujoco_models.fresh(xml)), [])
                worker.give_back(model, handle)
            self.assertEqual((worker.compiled, worker.loaded, worker.edited), (0, 3, 1))
            self.assertEqual(folder.rejected, [])

    def test_the_objects_of_a_full_model_are_matched_by_name_type_by_type(self):
        full = mujoco_models.fresh(fragment())
        self.assertTrue(mujoco_models.same_objects(full, objects(fragment(**OTHER_TRIAL))))
        self.assertFalse(mujoco_models.same_objects(full, objects(fragment(distractor=True))))


if __name__ == "__main__":
    unittest.main()
