"""Lessons: guided tours through the demo, from one data file a teacher can edit (``lessons.toml``)."""

from app.lessons.lesson import LESSONS_FILE, Lesson, LessonError, LessonStep, Scene, check_choices, load_lessons

__all__ = ["LESSONS_FILE", "Lesson", "LessonError", "LessonStep", "Scene", "check_choices", "load_lessons"]
