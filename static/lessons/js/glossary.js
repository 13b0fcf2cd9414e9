// The glossary: the lessons' frame (header, pager, typeset formulas) around one list of terms.
import { startLesson } from "./lesson.js";

startLesson();
