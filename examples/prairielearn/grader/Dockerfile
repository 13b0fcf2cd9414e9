# The PrairieLearn grader image for QuatLab questions. Build QuatLab's wheel, then the image,
# from the repository root:
#
#   python3 -m pip wheel --no-deps -w dist .
#   docker build -f examples/prairielearn/grader/Dockerfile -t yourcourse/quatlab-grader .
#
# and name it in the question's info.json (externalGradingOptions.image). A course secret may be
# baked in with a BuildKit secret (never a build arg: those stay in the image's history):
#
#   docker build --secret id=course_secret,src=course_secret -f ... .
#
# Without one, run.sh reads serverFilesCourse/quatlab/course_secret from the course repository.
FROM debian:bookworm-slim
# The student's Python is the system's /usr/bin/python3: add what students may use (python3-numpy).
RUN apt-get update && apt-get install -y --no-install-recommends python3 python3-venv g++ \
    && rm -rf /var/lib/apt/lists/*
# Student code runs as this user: no home, no shell, no groups.
RUN useradd --system --no-create-home --shell /usr/sbin/nologin quatlab-student
COPY dist/quatlab-*.whl /tmp/quatlab/
# QuatLab (the reference answers) in a venv only root can read; the student's Python cannot import it.
RUN python3 -m venv /opt/quatlab && /opt/quatlab/bin/pip install --no-cache-dir /tmp/quatlab/quatlab-*.whl \
    && rm -rf /tmp/quatlab && chmod -R go-rwx /opt/quatlab
RUN --mount=type=secret,id=course_secret,required=false \
    install -d -m 700 /etc/quatlab \
    && if [ -s /run/secrets/course_secret ]; then install -m 600 /run/secrets/course_secret /etc/quatlab/course_secret; fi
COPY examples/prairielearn/grader/run.sh /quatlab/run.sh
RUN chmod -R go-rwx /quatlab
