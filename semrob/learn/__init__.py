"""Learners: scikit-learn-style estimators that turn labelled observations into models."""
