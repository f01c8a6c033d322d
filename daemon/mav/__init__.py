"""The MAVLink edge: the dialect, units and decoding into the project's own types,
links, source filtering and signing, what goes back out, tlogs. Nothing above this
package sees a pymavlink object."""
